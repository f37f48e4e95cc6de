//! Mach-O universal ("fat") files: one file holding a dylib per CPU, the form macOS's loader
//! and FMI 2.0 importers on Apple silicon take from `binaries/darwin64/`, a folder that names
//! no CPU. Layout as Apple's `<mach-o/fat.h>` defines it: a big-endian `fat_header` (magic,
//! count), one `fat_arch` per slice (CPU type, subtype, offset, size, alignment), then the
//! slices, each unchanged (so an arm64 slice keeps its code signature).

/// `FAT_MAGIC`, big-endian.
const FAT_MAGIC: u32 = 0xcafe_babe;
/// `MH_MAGIC_64`: a 64-bit Mach-O file, little-endian on the CPUs macOS runs on.
const MH_MAGIC_64: u32 = 0xfeed_facf;
/// The capability bits of `cpusubtype` (`CPU_SUBTYPE_MASK`), which `fat_arch` leaves out.
const CPU_SUBTYPE_MASK: u32 = 0xff00_0000;
/// Each slice starts on a 16 KiB boundary (2^14), arm64's page size.
const ALIGN_LOG2: u32 = 14;

fn le_u32(bytes: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(bytes.get(at..at + 4)?.try_into().ok()?))
}

/// The CPU type and subtype of a thin 64-bit Mach-O file.
fn cpu(thin: &[u8]) -> Result<(u32, u32), String> {
    match (le_u32(thin, 0), le_u32(thin, 4), le_u32(thin, 8)) {
        (Some(MH_MAGIC_64), Some(cputype), Some(subtype)) => {
            Ok((cputype, subtype & !CPU_SUBTYPE_MASK))
        }
        _ => Err("a library to merge into a universal Mach-O file is no 64-bit Mach-O file".into()),
    }
}

fn aligned(offset: usize) -> usize {
    let align = 1 << ALIGN_LOG2;
    offset.div_ceil(align) * align
}

/// The universal file of the thin Mach-O files `slices`, in their order.
pub fn universal(slices: &[&[u8]]) -> Result<Vec<u8>, String> {
    let mut cpus = Vec::new();
    for slice in slices {
        let c = cpu(slice)?;
        if cpus.iter().any(|(t, _)| *t == c.0) {
            return Err(format!(
                "two libraries for CPU type {:#x} in one universal file",
                c.0
            ));
        }
        cpus.push(c);
    }
    let count = u32::try_from(slices.len()).map_err(|_| "too many slices")?;
    let mut out = Vec::new();
    out.extend(FAT_MAGIC.to_be_bytes());
    out.extend(count.to_be_bytes());
    let mut offset = aligned(8 + 20 * slices.len());
    let mut placed = Vec::new();
    for (slice, (cputype, subtype)) in slices.iter().zip(&cpus) {
        let (at, size) = (u32::try_from(offset), u32::try_from(slice.len()));
        let (Ok(at), Ok(size)) = (at, size) else {
            return Err("a universal Mach-O file cannot exceed 4 GiB".into());
        };
        for field in [*cputype, *subtype, at, size, ALIGN_LOG2] {
            out.extend(field.to_be_bytes());
        }
        placed.push(offset);
        offset = aligned(offset + slice.len());
    }
    for (slice, at) in slices.iter().zip(placed) {
        out.resize(at, 0);
        out.extend_from_slice(slice);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn thin(cputype: u32, subtype: u32, len: usize) -> Vec<u8> {
        let mut bytes = vec![0x5a; len];
        bytes[..4].copy_from_slice(&MH_MAGIC_64.to_le_bytes());
        bytes[4..8].copy_from_slice(&cputype.to_le_bytes());
        bytes[8..12].copy_from_slice(&subtype.to_le_bytes());
        bytes
    }

    fn be(bytes: &[u8], at: usize) -> u32 {
        u32::from_be_bytes(bytes[at..at + 4].try_into().unwrap())
    }

    #[test]
    fn slices_are_aligned_and_unchanged() {
        const X86_64: u32 = 0x0100_0007;
        const ARM64: u32 = 0x0100_000c;
        let (x86, arm) = (thin(X86_64, 3, 20_000), thin(ARM64, 0x8000_0000, 16));
        let fat = universal(&[&x86, &arm]).unwrap();
        assert_eq!((be(&fat, 0), be(&fat, 4)), (FAT_MAGIC, 2));
        let arch =
            |i: usize| -> Vec<u32> { (0..5).map(|f| be(&fat, 8 + 20 * i + 4 * f)).collect() };
        assert_eq!(arch(0), [X86_64, 3, 16384, 20_000, 14]);
        // The capability bit of the subtype is masked; the slice itself keeps it.
        assert_eq!(arch(1), [ARM64, 0, 16384 * 3, 16, 14]);
        assert_eq!(&fat[16384..16384 + 20_000], &x86[..]);
        assert_eq!(&fat[16384 * 3..], &arm[..]);
        assert!(universal(&[&x86, &x86])
            .unwrap_err()
            .contains("two libraries"));
        assert!(universal(&[b"\x7fELF...."]).is_err());
    }
}
