//! The FMI standard of an FMU: which library it carries (the cdylib packages `gimbal-fmi2` and
//! `gimbal-fmi3`, each exporting one standard's functions), where it is written, how its
//! platform folders and its identifier are named.

use std::path::{Path, PathBuf};

use gimbal_fmu::VariantEntry;

use crate::platform::Platform;

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Standard {
    Fmi2,
    Fmi3,
}

impl Standard {
    pub const ALL: [Standard; 2] = [Standard::Fmi2, Standard::Fmi3];

    /// `--fmi 2`, `--fmi 3.0,2`, ...
    pub fn parse_list(list: &str) -> Result<Vec<Standard>, String> {
        let mut standards = Vec::new();
        for item in list.split(',').map(str::trim) {
            let standard = match item {
                "2" | "2.0" => Standard::Fmi2,
                "3" | "3.0" => Standard::Fmi3,
                _ => {
                    return Err(format!(
                        "--fmi: '{item}' is not an FMI version; choose 2, 3 or 2,3"
                    ))
                }
            };
            if !standards.contains(&standard) {
                standards.push(standard);
            }
        }
        Ok(standards)
    }

    pub fn version(self) -> &'static str {
        match self {
            Standard::Fmi2 => "2.0",
            Standard::Fmi3 => "3.0",
        }
    }

    /// The cargo package of the library (build-fmu/cdylib/).
    pub fn package(self) -> &'static str {
        match self {
            Standard::Fmi2 => "gimbal-fmi2",
            Standard::Fmi3 => "gimbal-fmi3",
        }
    }

    /// The library's crate name, which names cargo's output file.
    pub fn lib_name(self) -> &'static str {
        match self {
            Standard::Fmi2 => "gimbal_fmi2",
            Standard::Fmi3 => "gimbal_fmi3",
        }
    }

    /// The cargo arguments for the user's `--features` of the fmu crate.
    pub fn cargo_features(extra: Option<&str>) -> Vec<String> {
        match extra {
            None => Vec::new(),
            Some(list) => {
                let features: Vec<String> = list
                    .split(',')
                    .map(str::trim)
                    .filter(|f| !f.is_empty())
                    .map(|f| format!("fmu/{f}"))
                    .collect();
                vec!["--features".into(), features.join(",")]
            }
        }
    }

    pub fn out_dir(self, out: &Path) -> PathBuf {
        match self {
            Standard::Fmi2 => out.to_owned(),
            Standard::Fmi3 => out.join("fmi3"),
        }
    }

    /// `binaries/<folder>/`: FMI 2.0's platform folder or FMI 3.0's platform tuple.
    pub fn folder(self, platform: &Platform) -> &'static str {
        match self {
            Standard::Fmi2 => platform.fmi2_folder,
            Standard::Fmi3 => platform.tuple,
        }
    }

    pub fn model_description(self, entry: &VariantEntry) -> String {
        match self {
            Standard::Fmi2 => (entry.model_description)(),
            Standard::Fmi3 => (entry.model_description_fmi3)(),
        }
    }

    /// The GUID (FMI 2.0) or instantiationToken (FMI 3.0) of `entry`'s FMU.
    pub fn identity(self, entry: &VariantEntry) -> &'static str {
        match self {
            Standard::Fmi2 => (entry.guid)(),
            Standard::Fmi3 => (entry.instantiation_token)(),
        }
    }

    /// The name of [`Standard::identity`]: the modelDescription's attribute.
    pub fn identity_name(self) -> &'static str {
        match self {
            Standard::Fmi2 => "guid",
            Standard::Fmi3 => "instantiationToken",
        }
    }

    /// The GUID (FMI 2.0) or instantiationToken (FMI 3.0), as the summary line shows it.
    pub fn token(self, entry: &VariantEntry) -> String {
        match self {
            Standard::Fmi2 => format!("GUID {}", self.identity(entry)),
            Standard::Fmi3 => format!("instantiationToken {}", self.identity(entry)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_and_features() {
        assert_eq!(Standard::parse_list("3"), Ok(vec![Standard::Fmi3]));
        assert_eq!(
            Standard::parse_list("2, 3.0,2"),
            Ok(vec![Standard::Fmi2, Standard::Fmi3])
        );
        let bad = Standard::parse_list("4").unwrap_err();
        assert!(bad.contains("'4' is not an FMI version"), "{bad}");
        assert_eq!(
            Standard::cargo_features(Some("panic-probe")),
            ["--features", "fmu/panic-probe"]
        );
        assert!(Standard::cargo_features(None).is_empty());
        assert_ne!(Standard::Fmi2.lib_name(), Standard::Fmi3.lib_name());
    }
}
