//! A trajectory carried out as ROS 2's trajectory controllers do: each point reached at its
//! `time_from_start`, each servo sent at the start of a segment with the speed that covers
//! the segment in its time; a new trajectory replaces the one running (the running one stops
//! where it is), and an empty one just stops it \[decided\]. Checked whole before a servo
//! moves: every name the KHR-2's, every point's positions inside the limits, times rising.

use std::sync::Arc;
use std::time::Duration;

use bsproxy_client::proto::khr2::{self, Joint};
use bsproxy_client::proto::ServoSpeed;
use tokio_util::sync::CancellationToken;

use super::board::Board;
use super::messages::Trajectory;
use super::pose::{self, Move, Refused};

/// A trajectory checked and turned into its segments' moves.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Each segment: when it starts from the trajectory's start, and its moves.
    pub segments: Vec<(Duration, Vec<Move>)>,
    /// When the last point is reached.
    pub ends: Duration,
}

/// Why a trajectory cannot be carried out.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Unplanned {
    /// A point or a name the board cannot take.
    #[error(transparent)]
    Refused(#[from] Refused),
    /// A point's positions do not pair with the names.
    #[error("point {point} has {positions} positions for {names} joints")]
    Unpaired {
        /// Which point.
        point: usize,
        /// Its positions.
        positions: usize,
        /// The names.
        names: usize,
    },
    /// A point not after the one before it.
    #[error("point {0} is not later than the one before it")]
    NotRising(usize),
}

/// The plan of `t`, from where the joints are now (`now`, radians by channel, if known).
pub fn plan(t: &Trajectory, now: &dyn Fn(&Joint) -> Option<f64>) -> Result<Plan, Unplanned> {
    let joints: Vec<&'static Joint> = t
        .names
        .iter()
        .map(|n| khr2::joint_named(n).ok_or_else(|| Refused::Unknown(n.clone())))
        .collect::<Result<_, _>>()?;
    let mut from: Vec<Option<f64>> = joints.iter().map(|j| now(j)).collect();
    let (mut start, mut segments) = (Duration::ZERO, Vec::new());
    for (i, point) in t.points.iter().enumerate() {
        if point.positions.len() != joints.len() {
            return Err(Unplanned::Unpaired {
                point: i,
                positions: point.positions.len(),
                names: joints.len(),
            });
        }
        if i > 0 && point.time_from_start <= start {
            return Err(Unplanned::NotRising(i));
        }
        let span = point.time_from_start.saturating_sub(start).as_secs_f64();
        let mut moves = Vec::with_capacity(joints.len());
        for ((joint, &to), was) in joints.iter().zip(&point.positions).zip(&mut from) {
            let rate = match (*was, span > 0.0) {
                (Some(was), true) => (to - was).abs() / span,
                _ => ServoSpeed::TOP_RADIANS_PER_SECOND,
            };
            moves.push(pose::move_to(joint, to, ServoSpeed::for_rate(rate))?);
            *was = Some(to);
        }
        segments.push((start, moves));
        start = point.time_from_start;
    }
    Ok(Plan {
        segments,
        ends: start,
    })
}

/// Carries `plan` out on `board` until done or `cancel`; the first failure.
pub async fn run(plan: Plan, board: Arc<Board>, cancel: CancellationToken) -> Result<(), String> {
    let began = tokio::time::Instant::now();
    for (at, moves) in plan.segments {
        tokio::select! {
            () = cancel.cancelled() => return Ok(()),
            () = tokio::time::sleep_until(began + at) => {}
        }
        board.pose(&moves).await?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros2::commands::messages::Point;

    fn trajectory(points: &[(f64, u64)]) -> Trajectory {
        Trajectory {
            names: vec!["left_knee".into()],
            points: points
                .iter()
                .map(|&(p, ms)| Point {
                    positions: vec![p],
                    time_from_start: Duration::from_millis(ms),
                })
                .collect(),
        }
    }

    #[test]
    fn each_segment_goes_at_the_speed_that_fills_its_time() {
        let standing = |_: &Joint| Some(0.0);
        let p = plan(&trajectory(&[(1.0, 1000), (0.0, 3000)]), &standing)
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(p.segments.len(), 2);
        assert_eq!(p.segments[1].0, Duration::from_millis(1000));
        // 1 rad in 1 s, then 1 rad in 2 s: the second half as fast.
        let (a, b) = (
            p.segments[0].1[0].speed.get(),
            p.segments[1].1[0].speed.get(),
        );
        assert_eq!((a, b), (13, 7));
        assert_eq!(p.ends, Duration::from_millis(3000));
        assert_eq!(
            plan(&trajectory(&[(0.5, 1000), (0.2, 1000)]), &standing),
            Err(Unplanned::NotRising(1))
        );
        assert!(matches!(
            plan(&trajectory(&[(0.5, 100), (-2.0, 200)]), &standing),
            Err(Unplanned::Refused(Refused::OutsideLimits { .. }))
        ));
    }
}
