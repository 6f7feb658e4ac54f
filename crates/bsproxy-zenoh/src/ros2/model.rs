//! The robot's model for ROS 2, as `robot_state_publisher` and rviz take it: the URDF on
//! `robot_description` and the frames no joint moves on `/tf_static`, both transient-local (a
//! late rviz gets them), and `/tf`, every moving link's frame from each positions sample (so
//! rviz draws the robot moving with no `robot_state_publisher`; \[decided\]: the bridge has the
//! model and its kinematics already, and the frames carry the sample's own stamp).

use std::time::{SystemTime, UNIX_EPOCH};

use bsproxy_client::proto::khr2::urdf;

use super::config::ModelPublishers;
use super::latched::Latched;
use super::messages;
use super::names::Node;
use super::topic::Topic;

/// The model's declared topics: `/tf` goes with the positions stream it is made from.
#[derive(Debug)]
pub struct Model {
    /// `/tf`, and the key of the stream whose samples it carries.
    pub tf: Option<(String, Topic)>,
    _fixed: Latched,
    _description: Latched,
}

impl Model {
    /// Declares `publishers` of `node` on `session`, the latched ones with what they hold.
    pub async fn declare(
        session: &zenoh::Session,
        node: &Node,
        publishers: &ModelPublishers,
    ) -> Result<Model, zenoh::Error> {
        let since_epoch = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .unwrap_or_default();
        let fixed = messages::tf(&messages::fixed(), since_epoch);
        let description = messages::string(&urdf::urdf());
        let tf = match &publishers.tf {
            Some((stream, p)) => Some((
                stream.clone(),
                Topic::declare(session, node, p, String::new()).await?,
            )),
            None => None,
        };
        Ok(Model {
            tf,
            _fixed: Latched::declare(session, node, &publishers.fixed, fixed).await?,
            _description: Latched::declare(session, node, &publishers.description, description)
                .await?,
        })
    }
}
