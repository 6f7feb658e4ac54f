//! The robot drawn in 3D: a recording's `/tf` against an outside library's forward kinematics
//! of the URDF (yourdfpy), at the joint angles of the positions logged with it, while the
//! robot plays a motion; the scene's messages in Foxglove's own schemas, decoded with the
//! descriptors the file and the live server carry; the URDF served to the 3D panel by HTTP.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

mod common;

use std::io::{Read, Write};
use std::time::Duration;

use bsproxy_client::proto::khr2;
use bsproxy_client::{blocking, Rcb3};
use bsproxy_e2e::Daemon;
use common::{python, report, Bridge};
use serde_json::{json, Value};

fn tempdir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("bsproxy-robot-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn urdf_path() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/khr2hv.urdf")
}

/// The model's joints as the outside reader takes them.
fn joints_file(dir: &std::path::Path) -> std::path::PathBuf {
    let joints: Vec<Value> = khr2::JOINTS
        .iter()
        .map(|j| {
            json!({ "channel": j.channel, "ros_name": j.ros_name, "direction": j.direction.sign() })
        })
        .collect();
    let path = dir.join("joints.json");
    std::fs::write(&path, Value::Array(joints).to_string()).unwrap();
    path
}

#[test]
fn a_recording_draws_the_robot_where_an_outside_library_puts_it() {
    let Some(py) = python(&["mcap", "yourdfpy", "google.protobuf"]) else {
        return;
    };
    let dir = tempdir("fk");
    let file = dir.join("moving.mcap");
    let daemon = Daemon::start(&[]);
    let bridge = Bridge::start(
        &daemon,
        &["--no-server", "--record", file.to_str().unwrap()],
    );
    bridge.wait_for("sampling stream=rcb3");
    let robot = blocking::Client::connect(&daemon.addr.to_string()).unwrap();
    let rcb3 = robot.open(|c| Rcb3::open(c, "/dev/ttyUSB0")).unwrap();
    // A motion that bends the legs and swings the arms while the file records.
    rcb3.run(|r| r.play(1)).unwrap();
    std::thread::sleep(Duration::from_secs(3));
    assert!(bridge.signal(libc::SIGINT).success());

    let joints = joints_file(&dir);
    let urdf = urdf_path();
    let read = report(
        &py,
        "scene.py",
        &[
            "mcap",
            file.to_str().unwrap(),
            urdf.to_str().unwrap(),
            joints.to_str().unwrap(),
        ],
    );
    assert_eq!(read["valid"], true, "yourdfpy: the URDF is not valid");
    for (topic, schema) in [
        ("/tf", "foxglove.FrameTransforms"),
        ("/robot/body", "foxglove.SceneUpdate"),
        ("/robot/feet", "foxglove.SceneUpdate"),
        ("/robot/imu", "foxglove.SceneUpdate"),
    ] {
        assert_eq!(read["schemas"][topic]["name"], schema, "{topic}");
        assert_eq!(read["schemas"][topic]["message_encoding"], "protobuf");
    }
    // One transform message per positions sample, each the same pose as the library's.
    let tf = read["counts"]["/tf"].as_u64().unwrap();
    let positions = read["counts"]["/rcb3/body/positions"].as_u64().unwrap();
    assert_eq!(tf, positions, "a /tf for every positions sample");
    assert!(read["pairs"].as_u64().unwrap() + 1 >= positions && positions > 100);
    assert!(
        read["widest_joint_rad"].as_f64().unwrap() > 0.3,
        "the motion moved nothing: {}",
        read["widest_joint_rad"]
    );
    let position = read["worst_position_m"].as_f64().unwrap();
    let rotation = read["worst_rotation_rad"].as_f64().unwrap();
    assert!(position < 1e-3, "a frame {position} m from the library's");
    assert!(
        rotation < 1e-3,
        "a frame turned {rotation} rad from the library's"
    );
    // The URDF's limits are the model's, in radians.
    for j in khr2::JOINTS {
        let limits = &read["limits"][j.ros_name];
        let (lo, hi) = j.limits;
        assert!(
            (limits[0].as_f64().unwrap() - lo.to_radians()).abs() < 1e-5,
            "{}",
            j.ros_name
        );
        assert!(
            (limits[1].as_f64().unwrap() - hi.to_radians()).abs() < 1e-5,
            "{}",
            j.ros_name
        );
    }
    // What a recording opened later draws: the body, both feet, the IMU, and the URDF itself.
    let shaped = khr2::body::links()
        .iter()
        .filter(|l| l.shape.is_some())
        .count();
    assert_eq!(read["body_frames"].as_array().unwrap().len(), shaped);
    assert_eq!(read["feet"][0]["arrows"], 8);
    assert_eq!(read["imu_arrow"][0]["frame"], khr2::body::IMU);
    assert_eq!(read["imu_arrow"][0]["arrows"], 1);
    assert_eq!(read["description"], khr2::urdf::urdf());

    // The README's picture is drawn from such a file by the repository's own script.
    let svg = dir.join("pose.svg");
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("pose.py");
    let drawn = std::process::Command::new(&py)
        .args([script.as_os_str(), file.as_os_str(), svg.as_os_str()])
        .output()
        .unwrap();
    assert!(
        drawn.status.success(),
        "{}",
        String::from_utf8_lossy(&drawn.stderr)
    );
    let picture = std::fs::read_to_string(&svg).unwrap();
    assert_eq!(
        picture.matches("<polygon").count(),
        2 * shaped,
        "a box per link, twice"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn no_scene_leaves_the_robot_out_of_a_recording() {
    let Some(py) = python(&["mcap"]) else { return };
    let dir = tempdir("plain");
    let file = dir.join("plain.mcap");
    let daemon = Daemon::start(&[]);
    let args = [
        "--no-server",
        "--no-scene",
        "--record",
        file.to_str().unwrap(),
    ];
    let bridge = Bridge::start(&daemon, &args);
    bridge.wait_for("sampling stream=rcb3");
    std::thread::sleep(Duration::from_secs(2));
    assert!(bridge.signal(libc::SIGINT).success());
    let read = report(&py, "reader.py", &[file.to_str().unwrap()]);
    let topics: Vec<&str> = read["channels"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|c| c["topic"].as_str())
        .collect();
    assert_eq!(topics.len(), 8, "{topics:?}");
    assert!(topics
        .iter()
        .all(|t| !t.starts_with("/robot") && *t != "/tf"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// A plain HTTP GET of `path` from the bridge's door at `ws` with `origin`; the answer whole.
fn get(ws: &str, path: &str, origin: &str) -> String {
    let addr = ws.trim_start_matches("ws://").trim_end_matches('/');
    let mut stream = std::net::TcpStream::connect(addr).unwrap();
    stream.set_read_timeout(Some(common::WAIT)).unwrap();
    let request = format!("GET {path} HTTP/1.1\r\nHost: {addr}\r\nOrigin: {origin}\r\n\r\n");
    stream.write_all(request.as_bytes()).unwrap();
    let mut answer = String::new();
    stream.read_to_string(&mut answer).unwrap();
    answer
}

#[test]
fn a_viewer_gets_the_scene_in_foxgloves_schemas_and_the_urdf_by_http() {
    let Some(py) = python(&["websockets", "google.protobuf"]) else {
        return;
    };
    let daemon = Daemon::start(&[]);
    let bridge = Bridge::start(&daemon, &["--listen", "127.0.0.1:0"]);
    let ws = bridge.ws.clone().unwrap();
    // The URDF comes every 10 s on its topic (at once by HTTP, below).
    let seen = report(&py, "scene.py", &["ws", &ws, "15"]);
    for topic in ["/tf", "/robot/body", "/robot/feet", "/robot/imu"] {
        let channel = &seen["channels"][topic];
        assert_eq!(channel["encoding"], "protobuf", "{topic}");
        assert_eq!(channel["schemaEncoding"], "protobuf", "{topic}");
        assert!(
            seen["samples"][topic].is_array(),
            "{topic}: nothing decoded: {seen}"
        );
    }
    assert_eq!(
        seen["channels"]["/tf"]["schemaName"],
        "foxglove.FrameTransforms"
    );
    let frames = seen["samples"]["/tf"].as_array().unwrap();
    assert_eq!(frames.len(), khr2::body::links().len() - 1);
    assert!(frames.contains(&json!("left_foot_link")));
    let foot = &seen["samples"]["/robot/feet"];
    assert!(
        *foot == json!(["left_foot_link"]) || *foot == json!(["right_foot_link"]),
        "{foot}"
    );
    assert_eq!(
        seen["channels"]["/robot_description"]["schemaName"],
        "std_msgs/msg/String"
    );
    assert_eq!(
        seen["samples"]["/robot_description"],
        khr2::urdf::urdf().len()
    );

    // The 3D panel's URDF layer fetches the file from the same port, from the app's origin.
    let answer = get(&ws, "/khr2hv.urdf", "https://app.foxglove.dev");
    assert!(answer.starts_with("HTTP/1.1 200 OK\r\n"), "{answer}");
    assert!(answer.contains("Access-Control-Allow-Origin: https://app.foxglove.dev\r\n"));
    assert!(
        answer.ends_with(&khr2::urdf::urdf()),
        "not the model's URDF"
    );
    // Another page's script gets nothing, and no other path is served.
    let evil = get(&ws, "/khr2hv.urdf", "https://evil.example");
    assert!(evil.starts_with("HTTP/1.1 403 "), "{evil}");
    assert!(!evil.contains("<robot"), "{evil}");
    let other = get(&ws, "/../../etc/passwd", "http://localhost");
    assert!(other.starts_with("HTTP/1.1 400 "), "{other}");
}
