//! The device policy: which names a client may open. A name must be absolute, free of `.` and
//! `..` components, and match the allowlist; on real hardware its canonical target (symlinks
//! resolved) must match the allowlist too and be a character device. So no message can make the
//! server open an arbitrary file.

use std::fmt;
use std::os::unix::fs::FileTypeExt;
use std::path::{Component, Path, PathBuf};

use globset::{GlobSet, GlobSetBuilder};

/// The default allowlist: I2C buses and the usual serial ports.
pub const DEFAULT_ALLOW: [&str; 7] = [
    "/dev/i2c-*",
    "/dev/i2c/*",
    "/dev/ttyUSB*",
    "/dev/ttyACM*",
    "/dev/ttyS*",
    "/dev/serial/by-id/*",
    "/dev/robot*",
];

/// Why a name was refused.
#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    /// The name does not match the allowlist.
    #[error("device '{name}' is not allowed by the server's device policy (allowed: {allowed})")]
    NotAllowed {
        /// The name asked for.
        name: String,
        /// The patterns, comma-separated.
        allowed: String,
    },
    /// The name resolves to a target outside the allowlist.
    #[error(
        "device '{name}' resolves to '{target}', which the server's device policy does not allow"
    )]
    TargetNotAllowed {
        /// The name asked for.
        name: String,
        /// Where it leads.
        target: String,
    },
    /// The target is not a character device.
    #[error("device '{name}' is not a character device")]
    NotCharDevice {
        /// The name asked for.
        name: String,
    },
    /// The name cannot be resolved.
    #[error("cannot open device '{name}': {source}")]
    Resolve {
        /// The name asked for.
        name: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// A pattern in the configuration is not a valid glob.
    #[error("--allow-device pattern '{pattern}' is not a valid glob: {reason}")]
    BadPattern {
        /// The pattern.
        pattern: String,
        /// Why.
        reason: String,
    },
}

/// The allowlist.
#[derive(Clone)]
pub struct DevicePolicy {
    patterns: Vec<String>,
    set: GlobSet,
}

impl fmt::Debug for DevicePolicy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("DevicePolicy")
            .field("patterns", &self.patterns)
            .finish()
    }
}

impl DevicePolicy {
    /// A policy from glob patterns (`*` does not cross `/`).
    pub fn new<S: AsRef<str>>(patterns: &[S]) -> Result<DevicePolicy, PolicyError> {
        let mut builder = GlobSetBuilder::new();
        for p in patterns {
            let glob = globset::GlobBuilder::new(p.as_ref())
                .literal_separator(true)
                .build()
                .map_err(|e| PolicyError::BadPattern {
                    pattern: p.as_ref().to_string(),
                    reason: e.kind().to_string(),
                })?;
            builder.add(glob);
        }
        let set = builder.build().map_err(|e| PolicyError::BadPattern {
            pattern: patterns
                .iter()
                .map(|p| p.as_ref())
                .collect::<Vec<_>>()
                .join(", "),
            reason: e.to_string(),
        })?;
        Ok(DevicePolicy {
            patterns: patterns.iter().map(|p| p.as_ref().to_string()).collect(),
            set,
        })
    }

    /// The default policy.
    pub fn default_policy() -> DevicePolicy {
        // The defaults are fixed, valid globs; an empty policy (refusing everything) is the safe
        // fallback should that ever change.
        DevicePolicy::new(&DEFAULT_ALLOW).unwrap_or_else(|_| DevicePolicy {
            patterns: Vec::new(),
            set: GlobSet::empty(),
        })
    }

    /// The patterns.
    pub fn patterns(&self) -> &[String] {
        &self.patterns
    }

    fn not_allowed(&self, name: &str) -> PolicyError {
        PolicyError::NotAllowed {
            name: name.to_string(),
            allowed: self.patterns.join(", "),
        }
    }

    /// Checks a name as given: absolute, no `.`/`..`, matching the allowlist.
    pub fn check_name(&self, name: &str) -> Result<(), PolicyError> {
        let path = Path::new(name);
        let clean = path.is_absolute()
            && path
                .components()
                .all(|c| matches!(c, Component::RootDir | Component::Normal(_)))
            && !name.contains("//");
        if clean && self.set.is_match(path) {
            Ok(())
        } else {
            Err(self.not_allowed(name))
        }
    }

    /// Checks a name for a real device and returns its canonical path, the key under which it
    /// is shared.
    pub fn resolve(&self, name: &str) -> Result<PathBuf, PolicyError> {
        self.check_name(name)?;
        let target = std::fs::canonicalize(name).map_err(|source| PolicyError::Resolve {
            name: name.to_string(),
            source,
        })?;
        if !self.set.is_match(&target) {
            return Err(PolicyError::TargetNotAllowed {
                name: name.to_string(),
                target: target.display().to_string(),
            });
        }
        let meta = std::fs::metadata(&target).map_err(|source| PolicyError::Resolve {
            name: name.to_string(),
            source,
        })?;
        if !meta.file_type().is_char_device() {
            return Err(PolicyError::NotCharDevice {
                name: name.to_string(),
            });
        }
        Ok(target)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_policy_allows_the_usual_devices() {
        let p = DevicePolicy::default_policy();
        for name in [
            "/dev/i2c-0",
            "/dev/i2c/0",
            "/dev/ttyUSB0",
            "/dev/ttyS0",
            "/dev/robot-rcb3",
        ] {
            assert!(p.check_name(name).is_ok(), "{name}");
        }
    }

    #[test]
    fn traversal_and_other_files_are_refused() {
        let p = DevicePolicy::default_policy();
        for name in [
            "/etc/passwd",
            "/dev/i2c-0/../../etc/passwd",
            "/dev/./ttyS0",
            "dev/ttyS0",
            "/dev/ttyS0/x",
            "//dev/ttyS0",
            "/dev/sda",
        ] {
            assert!(p.check_name(name).is_err(), "{name}");
        }
        let text = p.check_name("/etc/passwd").unwrap_err().to_string();
        assert!(
            text.starts_with("device '/etc/passwd' is not allowed by the server's device policy")
        );
    }

    #[test]
    fn resolve_requires_a_character_device() {
        let dir = std::env::temp_dir().join(format!("bsproxy-policy-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("robot-fake");
        std::fs::write(&file, b"x").unwrap();
        let pattern = format!("{}/*", dir.display());
        let p = DevicePolicy::new(&[pattern.as_str(), "/dev/null"]).unwrap();
        let err = p.resolve(file.to_str().unwrap()).unwrap_err();
        assert!(matches!(err, PolicyError::NotCharDevice { .. }), "{err}");
        // A symlink to an allowed character device resolves to it.
        let link = dir.join("robot-null");
        let _ = std::fs::remove_file(&link);
        std::os::unix::fs::symlink("/dev/null", &link).unwrap();
        assert_eq!(
            p.resolve(link.to_str().unwrap()).unwrap(),
            PathBuf::from("/dev/null")
        );
        // A symlink out of the allowlist is refused even though its name matches.
        let escape = dir.join("robot-escape");
        let _ = std::fs::remove_file(&escape);
        std::os::unix::fs::symlink("/dev/zero", &escape).unwrap();
        assert!(matches!(
            p.resolve(escape.to_str().unwrap()),
            Err(PolicyError::TargetNotAllowed { .. })
        ));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
