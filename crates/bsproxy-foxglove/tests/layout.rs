//! The layout in the repository (`crates/bsproxy-foxglove/layouts/khr2.json`) names what the bridge
//! serves: every topic its panels read is one the bridge advertises with the KHR-2's streams,
//! every plotted field is one the topic's schema has, the knees it plots are the model's, and
//! its URDF layer fetches from where the bridge serves the URDF.

#![allow(clippy::unwrap_used, clippy::indexing_slicing)]

use bsproxy_client::proto::khr2;
use bsproxy_foxglove::config::{khr2_streams, DEFAULT_LISTEN};
use bsproxy_foxglove::{gate, messages, scene};
use serde_json::Value;

fn layout() -> Value {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("layouts/khr2.json");
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn the_layout_reads_what_the_bridge_serves() {
    let layout = layout();
    let streams = khr2_streams();
    let stream_of = |topic: &str| {
        streams
            .iter()
            .find(|s| format!("/{}", s.path_key()) == topic)
    };
    let scene_topics = [scene::TF, scene::BODY, scene::FEET, scene::IMU];
    let mut plotted = 0;
    for (id, panel) in layout["configById"].as_object().unwrap() {
        for path in panel["paths"].as_array().into_iter().flatten() {
            let value = path["value"].as_str().unwrap();
            let (topic, field) = value.split_once('.').unwrap();
            let stream = stream_of(topic).unwrap_or_else(|| panic!("{id}: {topic} is not served"));
            let field = field.split('[').next().unwrap();
            let (_, schema) = messages::schema(stream.device).unwrap();
            assert!(
                schema["properties"].get(field).is_some(),
                "{id}: {topic} has no field {field}"
            );
            plotted += 1;
        }
        for topic in panel["topics"]
            .as_object()
            .into_iter()
            .flatten()
            .map(|(t, _)| t)
        {
            assert!(
                scene_topics.contains(&topic.as_str()),
                "{id}: {topic} is not served"
            );
        }
    }
    assert!(plotted >= 6, "{plotted} plotted fields");
    let knees = [khr2::LEFT_KNEE.channel, khr2::RIGHT_KNEE.channel]
        .map(|c| format!("/rcb3/body/positions.position[{c}]"));
    let text = layout.to_string();
    for knee in &knees {
        assert!(
            text.contains(knee.as_str()),
            "the layout does not plot {knee}"
        );
    }
    let urdf = &layout["configById"]["3D!khr2"]["layers"]["khr2hv"];
    assert_eq!(urdf["layerId"], "foxglove.Urdf");
    assert_eq!(urdf["controlMode"], "transforms");
    assert_eq!(urdf["topic"], scene::DESCRIPTION);
    let url = format!("http://{DEFAULT_LISTEN}{}", gate::request::URDF_PATH);
    assert_eq!(urdf["url"], url.as_str());
    let floor = &layout["configById"]["3D!khr2"]["layers"]["floor"]["position"][2];
    assert!((floor.as_f64().unwrap() + khr2::body::BASE_HEIGHT).abs() < 1e-9);
}
