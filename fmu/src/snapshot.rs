//! Self-contained serialized FMU state (a leaf: it knows no instance and no registry).
//!
//! Layout (integers little-endian):
//! `MAGIC (8) | format version u16 | GUID length u16 | GUID | payload length u32 | payload |
//! checksum (first 8 bytes of SHA-256 over everything before it)`.
//! The payload is the instance's dynamic state in postcard (f64 as its 8 raw bytes, so
//! bit-exact). The GUID changes with the variable table and the crate version, so a blob from
//! another variant or release is refused rather than misread.

use serde::{de::DeserializeOwned, Serialize};
use sha2::{Digest, Sha256};

const MAGIC: &[u8; 8] = b"GIMBALFS";
/// 2: the state records the interface (Co-Simulation or Model Exchange) it was taken in.
/// 3: the controller's state carries the adaptive feedforward's estimators and the
/// estimates shown as outputs.
/// 4: the controller's parameters carry its sensors' and its state their low-passes.
/// 5: every variant carries the aircraft boundary (carrier frame, mount, aircraft motion).
/// 6: the closed loop carries its sensors' low-pass states while no bandwidth is on (Model
/// Exchange continuous states).
/// 7: the instance carries the times fmi2SetTime may not go before (Model Exchange).
/// 8: the bus voltage u_bus, E_bus, the power outputs and the drives' parameters.
/// 9: the plant's parameters carry the two-body inertias and the end stops, its state the
/// stops' contact and the base rate of the previous advance.
/// 10: the controller's parameters carry the pointing loop's and the gyros' placement, its
/// state the pointing loop's memory, its last command the pointing outputs.
const FORMAT_VERSION: u16 = 10;
const CHECKSUM_LEN: usize = 8;
const HEADER_LEN: usize = MAGIC.len() + 2 + 2;

fn checksum(bytes: &[u8]) -> [u8; CHECKSUM_LEN] {
    let digest = Sha256::digest(bytes);
    digest[..CHECKSUM_LEN]
        .try_into()
        .expect("SHA-256 is longer than the checksum")
}

pub fn encode<T: Serialize>(guid: &str, value: &T) -> Result<Vec<u8>, String> {
    let payload =
        postcard::to_allocvec(value).map_err(|e| format!("cannot serialize the FMU state: {e}"))?;
    let guid_len = u16::try_from(guid.len()).expect("a GUID is short");
    let payload_len =
        u32::try_from(payload.len()).map_err(|_| "the FMU state exceeds 4 GiB".to_owned())?;
    let mut out = Vec::with_capacity(HEADER_LEN + guid.len() + 4 + payload.len() + CHECKSUM_LEN);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&guid_len.to_le_bytes());
    out.extend_from_slice(guid.as_bytes());
    out.extend_from_slice(&payload_len.to_le_bytes());
    out.extend_from_slice(&payload);
    let sum = checksum(&out);
    out.extend_from_slice(&sum);
    Ok(out)
}

/// Read `n` bytes at `*at`, or report the blob as truncated.
fn take<'a>(bytes: &'a [u8], at: &mut usize, n: usize) -> Result<&'a [u8], String> {
    let part = bytes.get(*at..*at + n).ok_or_else(|| {
        format!(
            "the serialized FMU state is truncated ({} bytes)",
            bytes.len()
        )
    })?;
    *at += n;
    Ok(part)
}

/// The model identifier of the FMU with GUID `guid`, if this binary knows it (for messages).
pub type OwnerOf = fn(guid: &str) -> Option<&'static str>;

/// The state in `bytes` if it is a well-formed blob of the FMU with GUID `guid`; `owner_of`
/// names the FMU a foreign blob belongs to.
pub fn decode<T: DeserializeOwned>(
    guid: &str,
    bytes: &[u8],
    owner_of: OwnerOf,
) -> Result<T, String> {
    let mut at = 0;
    if take(bytes, &mut at, MAGIC.len())? != MAGIC {
        return Err(
            "these bytes are not a serialized gimbal-fmu FMU state (wrong magic number)".into(),
        );
    }
    let version = u16::from_le_bytes(take(bytes, &mut at, 2)?.try_into().expect("2 bytes"));
    if version != FORMAT_VERSION {
        return Err(format!(
            "the serialized FMU state has format version {version}, this FMU reads version {FORMAT_VERSION}: a state serialized by another version of these FMUs cannot be restored; take the state again with this FMU, or restore it with the FMU version that wrote it"
        ));
    }
    let guid_len = u16::from_le_bytes(take(bytes, &mut at, 2)?.try_into().expect("2 bytes"));
    let blob_guid = take(bytes, &mut at, usize::from(guid_len))?.to_vec();
    let payload_len = u32::from_le_bytes(take(bytes, &mut at, 4)?.try_into().expect("4 bytes"));
    let payload = take(bytes, &mut at, payload_len as usize)?;
    let body_len = at;
    let sum = take(bytes, &mut at, CHECKSUM_LEN)?;
    if at != bytes.len() {
        return Err(format!(
            "the serialized FMU state has {} unexpected trailing bytes",
            bytes.len() - at
        ));
    }
    if sum != checksum(&bytes[..body_len]) {
        return Err("the serialized FMU state is corrupted (checksum mismatch)".into());
    }
    if blob_guid != guid.as_bytes() {
        let blob_guid = String::from_utf8_lossy(&blob_guid);
        let owner = owner_of(&blob_guid).unwrap_or("an unknown FMU or another release");
        return Err(format!("the serialized FMU state belongs to GUID {blob_guid} ({owner}), not to this FMU's GUID {guid}"));
    }
    match postcard::take_from_bytes(payload) {
        Ok((value, [])) => Ok(value),
        Ok((_, rest)) => Err(format!(
            "the serialized FMU state payload has {} unread bytes",
            rest.len()
        )),
        Err(e) => Err(format!(
            "the serialized FMU state payload cannot be read: {e}"
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GUID: &str = "{00000000-0000-8000-8000-000000000000}";
    const NONE: OwnerOf = |_| None;

    #[test]
    fn round_trip_is_bit_exact() {
        let value = (
            f64::from_bits(0x7ff8_dead_beef_0001),
            -0.0_f64,
            1e-310_f64,
            vec![1_i32, -2],
        );
        let blob = encode(GUID, &value).unwrap();
        let back: (f64, f64, f64, Vec<i32>) = decode(GUID, &blob, NONE).unwrap();
        assert_eq!(back.0.to_bits(), value.0.to_bits());
        assert_eq!(back.1.to_bits(), value.1.to_bits());
        assert_eq!(back.2.to_bits(), value.2.to_bits());
        assert_eq!(back.3, value.3);
    }

    #[test]
    fn corrupted_truncated_and_foreign_blobs_are_refused() {
        let blob = encode(GUID, &42.0_f64).unwrap();
        for n in 0..blob.len() {
            let err = decode::<f64>(GUID, &blob[..n], NONE).unwrap_err();
            assert!(
                err.contains("truncated") || err.contains("magic"),
                "{n}: {err}"
            );
        }
        for i in MAGIC.len() + 4..blob.len() {
            let mut bad = blob.clone();
            bad[i] ^= 0x10;
            assert!(
                decode::<f64>(GUID, &bad, NONE).is_err(),
                "flipped byte {i} accepted"
            );
        }
        let mut long = blob.clone();
        long.push(0);
        assert!(decode::<f64>(GUID, &long, NONE)
            .unwrap_err()
            .contains("trailing"));
        let mut bad = blob.clone();
        bad[0] = b'X';
        assert!(decode::<f64>(GUID, &bad, NONE)
            .unwrap_err()
            .contains("magic"));
        let mut bad = blob.clone();
        // A blob of the previous format (the release before this one's): refused, saying why.
        let previous = FORMAT_VERSION - 1;
        bad[MAGIC.len()..MAGIC.len() + 2].copy_from_slice(&previous.to_le_bytes());
        let err = decode::<f64>(GUID, &bad, NONE).unwrap_err();
        assert!(err.contains(&format!("version {previous}")), "{err}");
        assert!(
            err.contains(&format!("reads version {FORMAT_VERSION}"))
                && err.contains("take the state again with this FMU")
                && err.contains("restore it with the FMU version that wrote it"),
            "{err}"
        );
        let other = "{11111111-0000-8000-8000-000000000000}";
        let err = decode::<f64>(other, &blob, NONE).unwrap_err();
        assert!(
            err.contains("belongs to GUID") && err.contains(GUID),
            "{err}"
        );
    }
}
