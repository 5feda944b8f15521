//! DDS plumbing shared by the node, the stand-in robot and the tests: a
//! participant on a domain (127.0.0.1 only when asked), the QoS profiles
//! of ROS 2's conventions, and typed topics from resolved names.

use std::net::Ipv4Addr;
use std::time::Duration;

use ros2_client::dds::rustdds::{DomainParticipantBuilder, Topic};
use ros2_client::qos::{Durability, History, QosProfile, Reliability, WhenFull};
use ros2_client::{Context, MessageTypeName, Name, Node, NodeName, NodeOptions};

use hexnav_msgs::RosMessage;

/// Where the DDS traffic may go.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Domain {
    /// The DDS domain (`ROS_DOMAIN_ID`).
    pub id: u16,
    /// Send and listen on 127.0.0.1 only.
    pub localhost_only: bool,
}

impl Domain {
    /// The domain the `ROS_*` environment names, loopback only if it or
    /// `localhost_only` (a command-line flag) says so.
    pub fn from_env(localhost_only: bool) -> Result<Self, super::args::RosArgsError> {
        let env = super::args::RosEnv::from_env()?;
        Ok(Domain {
            id: env.domain_id,
            localhost_only: env.localhost_only || localhost_only,
        })
    }

    /// Domain `id` on loopback only (tests, benchmarks, demos).
    pub fn loopback(id: u16) -> Self {
        Domain {
            id,
            localhost_only: true,
        }
    }
}

/// A ROS 2 context on `domain`: its own DDS participant, restricted to
/// 127.0.0.1 when `domain.localhost_only`.
pub fn context(domain: Domain) -> anyhow::Result<Context> {
    let mut builder = DomainParticipantBuilder::new(domain.id);
    if domain.localhost_only {
        builder = builder.with_only_networks([Ipv4Addr::LOCALHOST]);
    }
    let participant = builder
        .build()
        .map_err(|e| anyhow::anyhow!("DDS participant on domain {}: {e:?}", domain.id))?;
    Context::from_domain_participant(participant)
        .map_err(|e| anyhow::anyhow!("ROS 2 context on domain {}: {e:?}", domain.id))
}

/// A node `name` in namespace `ns` of a new context on `domain`.
pub fn node(domain: Domain, ns: &str, name: &str, options: NodeOptions) -> anyhow::Result<Node> {
    let ctx = context(domain)?;
    let node_name =
        NodeName::new(ns, name).map_err(|e| anyhow::anyhow!("node name {ns}/{name}: {e:?}"))?;
    ctx.new_node(node_name, options)
        .map_err(|e| anyhow::anyhow!("node {ns}/{name}: {e:?}"))
}

/// The runtime the node, the player and the simulator run on: two workers
/// (the DDS spinner and the intake loop), timers, signals.
pub fn runtime() -> anyhow::Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| anyhow::anyhow!("starting the async runtime: {e}"))
}

/// A node's spinner running on the current runtime (exactly one a node:
/// two on one context make discovery hang).
pub struct Spinning(tokio::task::JoinHandle<Result<(), ros2_client::CreateError>>);

impl Spinning {
    /// Starts `node`'s spinner.
    pub fn start(node: &mut Node) -> anyhow::Result<Self> {
        let spinner = node
            .spinner()
            .map_err(|e| anyhow::anyhow!("node spinner: {e:?}"))?;
        Ok(Spinning(tokio::spawn(spinner.spin())))
    }

    /// Stops it, waiting up to 2 s; then the node can be dropped (and with
    /// it the context), so peers are told it left.
    pub async fn stop(self, node: &Node) {
        node.stop_spinner();
        match tokio::time::timeout(Duration::from_secs(2), self.0).await {
            Ok(Ok(Ok(()))) => {}
            Ok(Ok(Err(e))) => tracing::warn!("node spinner: {e:?}"),
            Ok(Err(e)) => tracing::warn!("node spinner task: {e}"),
            Err(_) => tracing::warn!("node spinner did not stop within 2 s"),
        }
    }
}

/// `sensor_msgs`-style data (clouds): best effort, keep last 5, volatile.
pub fn sensor_data() -> QosProfile {
    QosProfile::subscription_default().history(History::KeepLast { depth: 5 })
}

/// Reliable, keep last `depth`, volatile (ROS 2's default profile).
pub fn reliable(depth: usize) -> QosProfile {
    QosProfile::subscription_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::Wait(Duration::from_millis(100)),
        })
        .history(History::KeepLast { depth })
}

/// Best effort, keep last `depth`: a reader that matches every writer.
pub fn best_effort(depth: usize) -> QosProfile {
    QosProfile::subscription_default().history(History::KeepLast { depth })
}

/// Reliable, transient local, keep last `depth` ("latched": `/tf_static`,
/// and the latest map and plan for a visualiser that starts late).
pub fn latched(depth: usize) -> QosProfile {
    reliable(depth).durability(Durability::TransientLocal)
}

/// The DDS type name of a wire type (`sensor_msgs/msg/PointCloud2` ->
/// package `sensor_msgs`, type `PointCloud2`).
pub fn type_name<T: RosMessage>() -> MessageTypeName {
    let mut parts = T::TYPE_NAME.split('/');
    let package = parts.next().unwrap_or_default();
    let name = parts.next_back().unwrap_or_default();
    MessageTypeName::new(package, name)
}

/// A publisher of `T` on the resolved topic `name`.
pub fn publisher<T: RosMessage>(
    node: &mut Node,
    name: &str,
    qos: &QosProfile,
) -> anyhow::Result<ros2_client::Publisher<T>> {
    let t = topic::<T>(node, name, qos)?;
    node.create_publisher(&t, None)
        .map_err(|e| anyhow::anyhow!("publishing {name}: {e:?}"))
}

/// A subscription to `T` on the resolved topic `name`.
pub fn subscription<T: RosMessage + 'static>(
    node: &mut Node,
    name: &str,
    qos: &QosProfile,
) -> anyhow::Result<ros2_client::Subscription<T>> {
    let t = topic::<T>(node, name, qos)?;
    node.create_subscription(&t, None)
        .map_err(|e| anyhow::anyhow!("subscribing to {name}: {e:?}"))
}

/// The DDS topic of a resolved (absolute) ROS topic name and a wire type.
pub fn topic<T: RosMessage>(
    node: &Node,
    resolved: &str,
    qos: &QosProfile,
) -> anyhow::Result<Topic> {
    let name = Name::parse(resolved).map_err(|e| anyhow::anyhow!("topic {resolved}: {e:?}"))?;
    node.create_topic(&name, type_name::<T>(), qos)
        .map_err(|e| anyhow::anyhow!("topic {resolved}: {e:?}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use hexnav_msgs::sensor_msgs::PointCloud2;

    #[test]
    fn type_names_are_the_dds_names_of_ros_2() {
        assert_eq!(
            type_name::<PointCloud2>().dds_msg_type(),
            "sensor_msgs::msg::dds_::PointCloud2_"
        );
        assert_eq!(
            type_name::<hexnav_msgs::hexnav_msgs::GaitPlan>().dds_msg_type(),
            "hexnav_msgs::msg::dds_::GaitPlan_"
        );
    }
}
