//! A joint command as the board's moves, all or nothing: every name the KHR-2's, one position
//! per name, every position inside the joint's limits, or nothing moves and the refusal says
//! why \[decided: a humanoid moved in part is worse than not moved\]. A velocity, when given,
//! sets that servo's speed (the lowest that turns it that fast); without one, the default.

use bsproxy_client::proto::khr2::{self, Joint};
use bsproxy_client::proto::{ServoPos, ServoSpeed};

/// The speed of a move with no velocity given, as `bsproxy-cli rcb3 move` has it.
pub const DEFAULT_SPEED: u8 = crate::commands::DEFAULT_SPEED;

/// One servo's move.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Move {
    /// The joint.
    pub joint: &'static Joint,
    /// Where its servo goes.
    pub pos: ServoPos,
    /// How fast.
    pub speed: ServoSpeed,
}

/// Why a command moves nothing.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Refused {
    /// It names no joint.
    #[error("it names no joint")]
    Empty,
    /// Its names and positions do not pair up.
    #[error("{names} names and {positions} positions")]
    Unpaired {
        /// How many names.
        names: usize,
        /// How many positions.
        positions: usize,
    },
    /// A name the KHR-2 has no joint by.
    #[error("{0:?} is no joint of the KHR-2 (its names: head_yaw, left_knee, …)")]
    Unknown(String),
    /// A position outside the joint's limits.
    #[error("{joint} to {radians:.4} rad is outside its limits {lo:.4}..{hi:.4} rad")]
    OutsideLimits {
        /// The joint's name.
        joint: &'static str,
        /// Where it was sent.
        radians: f64,
        /// Its lowest.
        lo: f64,
        /// Its highest.
        hi: f64,
    },
}

impl Refused {
    /// What kind of refusal it is, for logging each kind once.
    pub fn kind(&self) -> String {
        match self {
            Refused::Unknown(name) => format!("unknown {name}"),
            Refused::OutsideLimits { joint, .. } => format!("limits {joint}"),
            other => other.to_string(),
        }
    }
}

/// The move of `joint` to `radians` at `speed`, inside its limits.
pub fn move_to(joint: &'static Joint, radians: f64, speed: ServoSpeed) -> Result<Move, Refused> {
    let (lo, hi) = (joint.limits.0.to_radians(), joint.limits.1.to_radians());
    let outside = Refused::OutsideLimits {
        joint: joint.ros_name,
        radians,
        lo,
        hi,
    };
    if !(lo..=hi).contains(&radians) {
        return Err(outside);
    }
    let pos = joint.raw_at(radians).ok_or(outside)?;
    Ok(Move { joint, pos, speed })
}

/// The moves `names` and `positions` (and `velocities`, if as many) ask for.
pub fn moves(
    names: &[String],
    positions: &[f64],
    velocities: &[f64],
) -> Result<Vec<Move>, Refused> {
    if names.is_empty() {
        return Err(Refused::Empty);
    }
    if names.len() != positions.len() {
        return Err(Refused::Unpaired {
            names: names.len(),
            positions: positions.len(),
        });
    }
    let default = ServoSpeed::new(DEFAULT_SPEED).unwrap_or(ServoSpeed::HIGHEST);
    names
        .iter()
        .zip(positions)
        .enumerate()
        .map(|(i, (name, &radians))| {
            let joint = khr2::joint_named(name).ok_or_else(|| Refused::Unknown(name.clone()))?;
            let speed = match velocities.get(i) {
                Some(&v) if velocities.len() == names.len() => ServoSpeed::for_rate(v.abs()),
                _ => default,
            };
            move_to(joint, radians, speed)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(n: &[&str]) -> Vec<String> {
        n.iter().map(ToString::to_string).collect()
    }

    #[test]
    fn a_command_moves_whole_or_not_at_all() {
        let knee = moves(&names(&["left_knee"]), &[0.5], &[]).unwrap_or_default();
        assert_eq!(knee.len(), 1);
        assert_eq!(knee[0].joint.ros_name, "left_knee");
        assert_eq!(knee[0].speed.get(), DEFAULT_SPEED);
        assert_eq!(Some(knee[0].pos), khr2::LEFT_KNEE.raw_at(0.5));
        let fast = moves(&names(&["left_knee"]), &[0.5], &[10.0]).unwrap_or_default();
        assert_eq!(fast[0].speed.get(), 122);
        // One joint past its limit, or one unknown name: nothing at all.
        let past = moves(&names(&["left_hip_roll", "left_knee"]), &[0.1, -1.0], &[]);
        assert!(matches!(
            past,
            Err(Refused::OutsideLimits {
                joint: "left_knee",
                ..
            })
        ));
        let unknown = moves(&names(&["left_knee", "tail"]), &[0.1, 0.1], &[]);
        assert_eq!(unknown, Err(Refused::Unknown("tail".into())));
        assert_eq!(moves(&[], &[], &[]), Err(Refused::Empty));
        assert!(matches!(
            moves(&names(&["left_knee"]), &[], &[]),
            Err(Refused::Unpaired { .. })
        ));
    }
}
