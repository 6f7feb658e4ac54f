//! The device policy: which names a client may open. A name must be absolute, free of `.` and
//! `..` components, and match the allowlist; on real hardware its canonical target (symlinks
//! resolved) must match the allowlist too and be a character device. So no message can make the
//! server open an arbitrary file.

use std::fmt;
use std::fs::File;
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
    /// The opened file is a character device of a kind the handle cannot use.
    #[error("device '{name}' is not {wanted} (it is character device {major}:{minor})")]
    WrongDevice {
        /// The name asked for.
        name: String,
        /// What it had to be.
        wanted: DeviceKind,
        /// Its major number.
        major: u32,
        /// Its minor number.
        minor: u32,
    },
    /// The file opened is not at the path the policy allowed: a directory on the way was
    /// swapped between the check and the open.
    #[error("device '{name}' moved while it was opened (opened {opened}, not {allowed}); refused")]
    Moved {
        /// The name asked for.
        name: String,
        /// Where the policy allowed.
        allowed: String,
        /// What the kernel says was opened.
        opened: String,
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

/// What an opened device must be, by the class of the handle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DeviceKind {
    /// An I2C adapter (`/dev/i2c-N`, major 89).
    I2cAdapter,
    /// A tty: a serial port, a USB serial adapter, a pty.
    Tty,
}

/// The major number of I2C adapters.
const I2C_MAJOR: u32 = 89;
/// The major numbers of ttys: the serial ports (4), the console and ptmx (5), the pty slaves
/// (136..143), USB ACM (166) and USB serial (188) adapters, low-density serial ports (204),
/// the hypervisor consoles (229).
const TTY_MAJORS: [std::ops::RangeInclusive<u32>; 6] =
    [4..=5, 136..=143, 166..=166, 188..=188, 204..=204, 229..=229];

impl DeviceKind {
    /// Whether a character device of this major number is of this kind.
    pub fn accepts(self, major: u32) -> bool {
        match self {
            DeviceKind::I2cAdapter => major == I2C_MAJOR,
            DeviceKind::Tty => TTY_MAJORS.iter().any(|r| r.contains(&major)),
        }
    }
}

impl fmt::Display for DeviceKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            DeviceKind::I2cAdapter => "an I2C adapter",
            DeviceKind::Tty => "a tty",
        })
    }
}

/// Opens `target` (a canonical path the policy allowed) without following a symlink, and
/// checks the file that was opened, not the name: a character device of `kind`. The returned
/// file is what the device is then opened through (as `/proc/self/fd/N`), so no swap of a
/// path between the check and the use can put another device in its place.
pub fn open_checked(name: &str, target: &Path, kind: DeviceKind) -> Result<File, PolicyError> {
    use std::os::unix::fs::{MetadataExt, OpenOptionsExt};
    let file = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .custom_flags(libc::O_NOFOLLOW | libc::O_NOCTTY | libc::O_NONBLOCK | libc::O_CLOEXEC)
        .open(target)
        .map_err(|source| PolicyError::Resolve {
            name: name.to_string(),
            source,
        })?;
    // O_NOFOLLOW covers the last component only; the kernel's own name for the open file says
    // whether a directory on the way was swapped too.
    let opened = std::fs::read_link(fd_path(&file)).map_err(|source| PolicyError::Resolve {
        name: name.to_string(),
        source,
    })?;
    if opened != target {
        return Err(PolicyError::Moved {
            name: name.to_string(),
            allowed: target.display().to_string(),
            opened: opened.display().to_string(),
        });
    }
    let meta = file.metadata().map_err(|source| PolicyError::Resolve {
        name: name.to_string(),
        source,
    })?;
    if !meta.file_type().is_char_device() {
        return Err(PolicyError::NotCharDevice {
            name: name.to_string(),
        });
    }
    let rdev = meta.rdev();
    let (major, minor) = (libc::major(rdev), libc::minor(rdev));
    if !kind.accepts(major) {
        return Err(PolicyError::WrongDevice {
            name: name.to_string(),
            wanted: kind,
            major,
            minor,
        });
    }
    Ok(file)
}

/// The path that opens the same file as `file` does.
pub fn fd_path(file: &File) -> PathBuf {
    use std::os::fd::AsRawFd;
    PathBuf::from(format!("/proc/self/fd/{}", file.as_raw_fd()))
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

impl PartialEq for DevicePolicy {
    fn eq(&self, other: &DevicePolicy) -> bool {
        self.patterns == other.patterns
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
    fn a_directory_swapped_on_the_way_is_seen_in_what_was_opened() {
        let dir = std::env::temp_dir().join(format!("bsproxy-moved-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("elsewhere")).unwrap();
        std::fs::write(dir.join("elsewhere/tty"), b"").unwrap();
        // The policy allowed dir/allowed/tty; by the open, `allowed` leads elsewhere.
        std::os::unix::fs::symlink(dir.join("elsewhere"), dir.join("allowed")).unwrap();
        let err = open_checked("/dev/ttyUSB0", &dir.join("allowed/tty"), DeviceKind::Tty);
        let _ = std::fs::remove_dir_all(&dir);
        assert!(matches!(err, Err(PolicyError::Moved { .. })), "{err:?}");
    }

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
