//! Where a device name leads: on real hardware a canonical path the device policy allows (the
//! key under which clients share it, whatever name each opened it by), on the simulated
//! robot one of its buses or ttys. The opener that goes with it is how its actor opens it.

use std::os::unix::fs::MetadataExt;
use std::path::Path;
use std::sync::Arc;

use bsproxy_proto::device::SerialType;
use bsproxy_proto::{DevClass, DevType};
use bsproxy_sim::SimRobot;

use crate::devices::i2c::I2cOpener;
use crate::devices::policy::{DeviceKind, DevicePolicy, PolicyError};
use crate::devices::registry::ResourceKey;
use crate::devices::serial::TtyOpener;

/// Where devices come from.
#[derive(Clone)]
pub enum DeviceSource {
    /// Real Linux devices: `/dev/i2c-N` and ttys.
    Linux,
    /// The simulated robot.
    Sim(Arc<SimRobot>),
}

impl std::fmt::Debug for DeviceSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DeviceSource::Linux => f.write_str("Linux"),
            DeviceSource::Sim(_) => f.write_str("Sim"),
        }
    }
}

/// A name that leads nowhere a handle of its type can go.
#[derive(Debug, thiserror::Error)]
pub enum NameError {
    /// The device policy refused the name.
    #[error(transparent)]
    Policy(#[from] PolicyError),
    /// An I2C bus asked for as a serial port.
    #[error("device '{name}' is an I2C bus; a {dev} needs a serial port")]
    IsBus {
        /// The name.
        name: String,
        /// The type asked for.
        dev: DevType,
    },
    /// A serial port asked for as an I2C bus.
    #[error("device '{name}' is a serial port; a {dev} needs an I2C bus")]
    IsTty {
        /// The name.
        name: String,
        /// The type asked for.
        dev: DevType,
    },
    /// The simulated robot has no such device.
    #[error(
        "device '{name}' does not exist on the simulated robot (I2C: {buses}; serial: {ttys})"
    )]
    Missing {
        /// The name.
        name: String,
        /// The robot's buses.
        buses: String,
        /// The robot's ttys.
        ttys: String,
    },
}

impl DeviceSource {
    /// The bus `name` leads to for a handle of type `dev`, under `policy`.
    pub fn bus(
        &self,
        policy: &DevicePolicy,
        dev: DevType,
        name: &str,
    ) -> Result<(ResourceKey, I2cOpener), NameError> {
        policy.check_name(name)?;
        match self {
            DeviceSource::Sim(robot) if SimRobot::is_bus_name(name) => {
                Ok((ResourceKey::SimBus, I2cOpener::Sim(robot.bus())))
            }
            DeviceSource::Sim(_) => Err(sim_miss(name, dev, DevClass::I2c)),
            DeviceSource::Linux => {
                let path = policy.resolve(name)?;
                Ok((
                    ResourceKey::I2cPath(path.clone()),
                    I2cOpener::Linux {
                        name: name.to_string(),
                        path,
                    },
                ))
            }
        }
    }

    /// The tty `name` leads to for a handle of type `dev`, under `policy`.
    pub fn tty(
        &self,
        policy: &DevicePolicy,
        dev: DevType,
        name: &str,
    ) -> Result<(ResourceKey, TtyOpener), NameError> {
        policy.check_name(name)?;
        match self {
            DeviceSource::Sim(robot) => {
                match SimRobot::tty_names().into_iter().find(|t| *t == name) {
                    Some(tty) => Ok((
                        ResourceKey::SimTty(tty),
                        TtyOpener::Sim(Arc::clone(robot), tty),
                    )),
                    None => Err(sim_miss(name, dev, DevClass::Serial)),
                }
            }
            DeviceSource::Linux => {
                let path = policy.resolve(name)?;
                Ok((
                    ResourceKey::TtyPath(path.clone()),
                    TtyOpener::Path {
                        name: name.to_string(),
                        path,
                        policy: policy.clone(),
                    },
                ))
            }
        }
    }

    /// The key of the tty a configured name (an `rcb3` entry, a failsafe's) names, if it is
    /// one there is now: the operator's names are taken as written, symlinks followed.
    pub fn tty_key(&self, name: &str) -> Option<ResourceKey> {
        match self {
            DeviceSource::Sim(_) => SimRobot::tty_names()
                .into_iter()
                .find(|t| *t == name)
                .map(ResourceKey::SimTty),
            DeviceSource::Linux => std::fs::canonicalize(Path::new(name))
                .ok()
                .map(ResourceKey::TtyPath),
        }
    }

    /// Why a failsafe configured on `name` could not stop an RCB-3 there, if it could not:
    /// the name leads nowhere the policy allows, to no device, to one that is not a tty (an
    /// I2C adapter, say), or, on the simulated robot, to a tty with no RCB-3 behind it.
    /// Nothing is opened: opening a tty can reset what is on it.
    pub fn failsafe_target_problem(&self, policy: &DevicePolicy, name: &str) -> Option<String> {
        let rcb3 = SerialType::Rcb3.dev_type();
        let problem = match self.tty(policy, rcb3, name) {
            Err(e) => e.to_string(),
            Ok((key, _)) if matches!(self, DeviceSource::Sim(_)) => {
                if self.known_rcb3().contains(&key) {
                    return None;
                }
                format!(
                    "device '{name}' has no RCB-3 on the simulated robot (its RCB-3 is {})",
                    bsproxy_sim::robot::RCB3_TTY
                )
            }
            Ok((key, _)) => match std::fs::metadata(key_text(&key)) {
                Ok(meta) if DeviceKind::Tty.accepts(libc::major(meta.rdev())) => return None,
                Ok(meta) => PolicyError::WrongDevice {
                    name: name.to_string(),
                    wanted: DeviceKind::Tty,
                    major: libc::major(meta.rdev()),
                    minor: libc::minor(meta.rdev()),
                }
                .to_string(),
                Err(source) => PolicyError::Resolve {
                    name: name.to_string(),
                    source,
                }
                .to_string(),
            },
        };
        Some(problem)
    }

    /// The ttys the device source itself knows as RCB-3s': the simulated robot's.
    pub fn known_rcb3(&self) -> Vec<ResourceKey> {
        match self {
            DeviceSource::Sim(_) => vec![ResourceKey::SimTty(bsproxy_sim::robot::RCB3_TTY)],
            DeviceSource::Linux => Vec::new(),
        }
    }
}

/// The canonical path of a real tty's key (for texts), or the simulated tty's name.
pub fn key_text(key: &ResourceKey) -> String {
    match key {
        ResourceKey::I2cPath(p) | ResourceKey::TtyPath(p) => p.display().to_string(),
        ResourceKey::SimBus => bsproxy_sim::robot::I2C_BUS_NAMES.join(" and "),
        ResourceKey::SimTty(name) => (*name).to_string(),
    }
}

/// Why the simulated robot has no `name` for a handle of `class`.
fn sim_miss(name: &str, dev: DevType, class: DevClass) -> NameError {
    let name = name.to_string();
    let is_tty = SimRobot::tty_names().contains(&name.as_str());
    match class {
        DevClass::Serial if SimRobot::is_bus_name(&name) => NameError::IsBus { name, dev },
        DevClass::I2c if is_tty => NameError::IsTty { name, dev },
        DevClass::I2c | DevClass::Serial => NameError::Missing {
            name,
            buses: bsproxy_sim::robot::I2C_BUS_NAMES.join(", "),
            ttys: SimRobot::tty_names().join(", "),
        },
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    /// On real hardware: a failsafe target that is no tty (`/dev/null`, character device
    /// 1:3, as an I2C adapter would be), missing, or outside the policy is named; a tty passes.
    #[test]
    fn a_failsafe_goes_only_on_a_tty_that_is_there_and_allowed() {
        let policy = DevicePolicy::new(&["/dev/null", "/dev/pts/*"]).unwrap();
        let linux = DeviceSource::Linux;
        let null = linux.failsafe_target_problem(&policy, "/dev/null").unwrap();
        assert!(
            null.contains("is not a tty (it is character device 1:3)"),
            "{null}"
        );
        let typo = linux
            .failsafe_target_problem(&policy, "/dev/pts/999999")
            .unwrap();
        assert!(typo.contains("No such file or directory"), "{typo}");
        let other = linux.failsafe_target_problem(&policy, "/dev/zero").unwrap();
        assert!(
            other.contains("not allowed by the server's device policy"),
            "{other}"
        );
        let (_master, _slave, tty) = bsproxy_sim::serial::bare_pty().unwrap();
        let tty = tty.to_str().unwrap();
        assert_eq!(linux.failsafe_target_problem(&policy, tty), None);
    }
}
