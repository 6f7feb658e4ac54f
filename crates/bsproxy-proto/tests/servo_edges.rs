//! Every servo of the KHR-2 table at exactly its limits and one raw step beyond: the check
//! accepts the first and refuses the second, at both edges of all 24 servos. The table is
//! written out here, as the README documents it, not read back from the code under test.

use bsproxy_proto::device::servo_limits::{degrees_to_raw, ServoLimits, ServoRange};
use bsproxy_proto::{ServoId, ServoPos};

/// The KHR-2's limits in tenths of a degree off centre, by RCB-3 channel, as the servos see
/// them: the knees bend one way (the left's servo is mounted reversed, so it bends to negative
/// degrees, the right's to positive), channels with no servo on a KHR-2 keep ±90.
const KHR2_TENTHS: [(i32, i32); 24] = [
    (-900, 900),   // 0 head yaw
    (-1350, 1350), // 1 left shoulder pitch
    (-900, 900),   // 2 left shoulder roll
    (-900, 900),   // 3 left elbow
    (-900, 900),   // 4 unused
    (-1350, 1350), // 5 right shoulder pitch
    (-900, 900),   // 6 right shoulder roll
    (-900, 900),   // 7 right elbow
    (-900, 900),   // 8 unused
    (-900, 900),   // 9 unused
    (-300, 300),   // 10 left hip roll
    (-900, 900),   // 11 left hip pitch
    (-1300, 100),  // 12 left knee
    (-600, 600),   // 13 left ankle pitch
    (-300, 300),   // 14 left ankle roll
    (-900, 900),   // 15 unused
    (-300, 300),   // 16 right hip roll
    (-900, 900),   // 17 right hip pitch
    (-100, 1300),  // 18 right knee: the mirror of the left
    (-600, 600),   // 19 right ankle pitch
    (-300, 300),   // 20 right ankle roll
    (-900, 900),   // 21..23 unused
    (-900, 900),
    (-900, 900),
];

/// The raw positions at an edge of `tenths` off centre: the last inside (rounding toward the
/// inside, where the edge falls between two raw steps) and the first beyond. 300 raw per 90
/// degrees is one raw step per three tenths of a degree: the offset is `tenths / 3`.
fn edge(tenths: i32, upper: bool) -> (u16, u16) {
    let inside = if upper {
        tenths.div_euclid(3)
    } else {
        -(-tenths).div_euclid(3)
    };
    let beyond = if upper { inside + 1 } else { inside - 1 };
    let raw = |offset: i32| u16::try_from(i32::from(ServoPos::CENTER) + offset).unwrap_or(0);
    (raw(inside), raw(beyond))
}

fn id(n: usize) -> ServoId {
    ServoId::new(u8::try_from(n).unwrap_or(0)).unwrap_or_else(|e| panic!("{e}"))
}

fn pos(raw: u16) -> ServoPos {
    ServoPos::new(raw).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn the_khr2_table_is_the_documented_one() {
    let limits = ServoLimits::khr2();
    for (n, (min, max)) in KHR2_TENTHS.iter().enumerate() {
        assert_eq!(
            limits.range(id(n)),
            ServoRange {
                min: *min,
                max: *max
            },
            "servo {n}"
        );
    }
}

#[test]
fn every_servo_moves_to_exactly_its_limits_and_not_one_step_beyond() {
    let limits = ServoLimits::khr2();
    for (n, (min, max)) in KHR2_TENTHS.iter().enumerate() {
        for (tenths, upper) in [(*min, false), (*max, true)] {
            let (inside, beyond) = edge(tenths, upper);
            assert!(
                limits.check(id(n), pos(inside)).is_ok(),
                "servo {n}: raw {inside} at its edge {tenths} tenths is refused"
            );
            let refused = limits.check(id(n), pos(beyond));
            assert!(
                refused.is_err(),
                "servo {n}: raw {beyond} past {tenths} tenths passes"
            );
        }
        // The edge asked in degrees, as the client asks it, rounds to a position inside.
        for degrees in [f64::from(*min) / 10.0, f64::from(*max) / 10.0] {
            let raw = degrees_to_raw(degrees).unwrap_or_else(|| panic!("{degrees}"));
            assert!(
                limits.check(id(n), raw).is_ok(),
                "servo {n} to {degrees} deg"
            );
        }
    }
}

#[test]
fn an_override_has_the_same_edges() {
    let mut limits = ServoLimits::khr2();
    let range = ServoRange::degrees(-45.0, 90.0).unwrap_or(ServoRange::FULL);
    assert_eq!(
        range,
        ServoRange {
            min: -450,
            max: 900
        }
    );
    limits.set(id(3), range);
    for (tenths, upper) in [(-450, false), (900, true)] {
        let (inside, beyond) = edge(tenths, upper);
        assert!(limits.check(id(3), pos(inside)).is_ok());
        assert!(limits.check(id(3), pos(beyond)).is_err());
    }
    // Its neighbours keep the table's.
    assert_eq!(
        limits.range(id(2)),
        ServoRange {
            min: -900,
            max: 900
        }
    );
    // A range must be a range, of finite angles the board can take.
    assert_eq!(ServoRange::degrees(10.0, -10.0), None);
    assert_eq!(ServoRange::degrees(f64::NAN, 10.0), None);
    assert_eq!(ServoRange::degrees(-10.0, f64::INFINITY), None);
    // Past raw 1 and 32767 (-4914.9 and +4914.9 degrees) is no position at all.
    assert_eq!(ServoRange::degrees(-5000.0, 10.0), None);
    assert_eq!(ServoRange::degrees(-10.0, 5000.0), None);
    assert_eq!(
        ServoRange::degrees(-147.4, 147.4),
        Some(ServoRange {
            min: -1474,
            max: 1474
        })
    );
    // FULL is the board's whole travel, raw 1 to 32767.
    assert!(ServoRange::FULL.contains(pos(1)) && ServoRange::FULL.contains(pos(32767)));
    assert_eq!(ServoRange::degrees(-4914.9, 4914.9), Some(ServoRange::FULL));
    assert_eq!(ServoRange::degrees(-4915.0, 0.0), None);
    assert!(!ServoRange {
        min: -1474,
        max: 1474
    }
    .contains(pos(1)));
}

#[test]
fn degrees_and_raw_positions_convert_both_ways() {
    let raw = |d: f64| degrees_to_raw(d).map(ServoPos::get);
    assert_eq!(raw(0.0), Some(16384));
    assert_eq!(raw(90.0), Some(16684));
    assert_eq!(raw(-90.0), Some(16084));
    assert_eq!(raw(45.0), Some(16534));
    // Rounded to the nearest step, a third of a degree.
    assert_eq!(raw(0.2), Some(16385));
    assert_eq!(raw(-0.1), Some(16384));
    // The board's whole travel, and no further.
    assert_eq!(raw(-4914.9), Some(1));
    assert_eq!(raw(4914.9), Some(32767));
    assert_eq!(raw(-4915.2), None);
    assert_eq!(raw(4915.2), None);
    use bsproxy_proto::device::servo_limits::raw_to_degrees;
    assert_eq!(raw_to_degrees(16384), 0.0);
    assert!((raw_to_degrees(16684) - 90.0).abs() < 1e-9);
    assert!((raw_to_degrees(16084) + 90.0).abs() < 1e-9);
    assert!((raw_to_degrees(16385) - 0.3).abs() < 1e-9);
    // The nearest double to each tenth, so it prints as the tenth.
    assert_eq!(raw_to_degrees(16451).to_string(), "20.1");
    assert_eq!(raw_to_degrees(16317).to_string(), "-20.1");
}

#[test]
fn a_refusal_says_where_and_what_the_limits_are() {
    let limits = ServoLimits::khr2();
    let knee = limits.range(id(18));
    assert_eq!((knee.min_degrees(), knee.max_degrees()), (-10.0, 130.0));
    assert_eq!(knee.to_string(), "-10.0..+130.0 deg");
    let err = limits
        .check(id(18), pos(16084))
        .err()
        .unwrap_or_else(|| panic!("the knee bent backwards"));
    assert_eq!(
        err.to_string(),
        "servo limits: servo 18 to -90.0 deg is outside its limits -10.0..+130.0 deg"
    );
    // Every servo, in port order.
    let all: Vec<_> = limits
        .iter()
        .map(|(servo, range)| (servo.get(), range))
        .collect();
    assert_eq!(all.len(), 24);
    for (n, (servo, range)) in all.iter().enumerate() {
        assert_eq!(usize::from(*servo), n);
        let (min, max) = KHR2_TENTHS[n];
        assert_eq!(*range, ServoRange { min, max });
    }
}

#[test]
fn a_rate_is_the_lowest_speed_that_reaches_it() {
    use bsproxy_proto::ServoSpeed;
    let top = ServoSpeed::TOP_RADIANS_PER_SECOND;
    assert_eq!(ServoSpeed::for_rate(top).get(), 127);
    assert_eq!(ServoSpeed::for_rate(top * 10.0).get(), 127);
    assert_eq!(ServoSpeed::for_rate(top / 2.0).get(), 64);
    assert_eq!(ServoSpeed::for_rate(0.0).get(), 1);
    assert_eq!(ServoSpeed::for_rate(-1.0).get(), 1);
    assert_eq!(ServoSpeed::for_rate(f64::NAN).get(), 1);
    // A speed never turns slower than asked.
    for rate in [0.1, 0.5, 1.0, 3.3, 7.0] {
        let speed = f64::from(ServoSpeed::for_rate(rate).get());
        assert!(speed / 127.0 * top >= rate, "{rate}");
    }
}
