//! `hexnav run`: the live ROS 2 node.

use std::time::Duration;

use clap::Args;

use hexnav::nav::names::{normalise_namespace, validate_node_name};
use hexnav::nav::params::Params;
use hexnav::ros::args::RosArgs;
use hexnav::ros::dds::Domain;
use hexnav::ros::node::{self, NodeConfig};

use super::replay::load_hexapod_model;
use super::{emit, CliError};

/// Run hexnav as a ROS 2 node beside a robot stack (DDS, no ROS install needed).
///
/// Subscribes to `points` (sensor_msgs/PointCloud2, best effort), `odom`
/// (nav_msgs/Odometry), `goal_pose` (geometry_msgs/PoseStamped, RViz's "2D
/// Goal Pose"), `/tf` and `/tf_static`; publishes `~/path` (nav_msgs/Path),
/// `~/gait_plan` (hexnav_msgs/GaitPlan), `~/height_map`
/// (grid_map_msgs/GridMap), the latest of each transient-local, `~/status`
/// (hexnav_msgs/NavigatorStatus) and, with `-p topics.cmd_vel:=cmd_vel`, a
/// geometry_msgs/Twist from the first gait command. Relative names go under
/// the namespace, `~/` under the node's name (/hexnav/path by default).
///
/// The standard ROS arguments follow `--ros-args`: `-r from:=to` remaps a
/// topic, `-r __ns:=/robot1` and `-r __node:=nav` set namespace and name,
/// `-p name:=value` and `--params-file FILE` set parameters (every key of
/// params/hexnav.yaml; `ros2 param get/set` work while it runs, a bad value
/// is refused with the reason), `-p use_sim_time:=true` stamps with /clock.
/// ROS_DOMAIN_ID picks the DDS domain; ROS_LOCALHOST_ONLY=1,
/// ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST or --localhost-only keep all DDS
/// traffic on 127.0.0.1.
///
/// It is a managed (lifecycle) node, as Nav2's servers are: the
/// lifecycle_msgs services `~/change_state`, `~/get_state`,
/// `~/get_available_states`, `~/get_available_transitions`,
/// `~/get_transition_graph` and the topic `~/transition_event`. With
/// `--autostart` (the default) it configures and activates itself;
/// `deactivate` publishes a stop and silences it, `shutdown` ends it (exit 0).
///
/// Ctrl-C or SIGTERM publishes a stop, leaves the graph and prints a summary.
///
/// Example: hexnav run --ros-args -r __ns:=/robot1 -r points:=/velodyne_points
///          --params-file params/hexnav.yaml
#[derive(Debug, Args)]
pub struct RunArgs {
    /// DDS on 127.0.0.1 only (as ROS_LOCALHOST_ONLY=1).
    #[arg(long)]
    pub localhost_only: bool,
    /// Stop after this many seconds (tests and demos) [default: run until Ctrl-C].
    #[arg(long, value_name = "SECONDS", value_parser = super::seconds)]
    pub duration: Option<f64>,
    /// Print the exit summary as JSON.
    #[arg(long)]
    pub json: bool,
    /// Configure and activate at start. With `--autostart false` the node
    /// is a managed node waiting unconfigured: `ros2 lifecycle set /hexnav
    /// configure`, then `activate` (a Nav2 lifecycle manager does both); it
    /// publishes only while active.
    #[arg(long, value_name = "BOOL", default_value_t = true, action = clap::ArgAction::Set)]
    pub autostart: bool,
    /// `--ros-args ...`: remapping, namespace, parameters (see above).
    #[arg(
        trailing_var_arg = true,
        allow_hyphen_values = true,
        value_name = "--ros-args ..."
    )]
    pub ros_args: Vec<String>,
}

/// What the command line and the environment say, checked.
pub struct Startup {
    /// The node's configuration, without the model.
    pub name: String,
    /// The namespace.
    pub namespace: String,
    /// The ROS arguments.
    pub ros: RosArgs,
    /// The parameters.
    pub params: Params,
    /// `use_sim_time`.
    pub use_sim_time: bool,
    /// Where DDS goes.
    pub domain: Domain,
}

/// Parses `--ros-args`, the parameter files and the `ROS_*` environment.
pub fn startup(args: &RunArgs) -> anyhow::Result<Startup> {
    let ros = RosArgs::parse(args.ros_args.iter().cloned())
        .map_err(|e| CliError::Usage(e.to_string()))?;
    let domain =
        Domain::from_env(args.localhost_only).map_err(|e| CliError::Usage(e.to_string()))?;
    let name = ros.node_name.clone().unwrap_or_else(|| "hexnav".into());
    validate_node_name(&name).map_err(|e| CliError::Usage(format!("-r __node:=: {e}")))?;
    let namespace = normalise_namespace(ros.namespace.as_deref().unwrap_or("/"))
        .map_err(|e| CliError::Usage(format!("-r __ns:=: {e}")))?;
    let texts: Vec<String> = ros
        .params_files
        .iter()
        .map(|p| super::read_text(p))
        .collect::<anyhow::Result<_>>()?;
    let mut texts: Vec<&str> = texts.iter().map(String::as_str).collect();
    let empty = format!("{name}:\n  ros__parameters: {{}}\n");
    if texts.is_empty() {
        texts.push(&empty);
    }
    let (params, sim_time) = Params::from_ros_files(&texts, &name, &ros.params_for(&name))
        .map_err(|e| CliError::Usage(format!("parameters: {e}")))?;
    Ok(Startup {
        domain,
        name,
        namespace,
        params,
        use_sim_time: sim_time.unwrap_or(false),
        ros,
    })
}

/// Runs the node until Ctrl-C, SIGTERM or `--duration`.
pub fn run(args: RunArgs) -> anyhow::Result<()> {
    let s = startup(&args)?;
    let (weights, model) = load_hexapod_model(&s.params)?;
    tracing::info!("weights {}", weights.display());
    let config = NodeConfig {
        name: s.name,
        namespace: s.namespace,
        remaps: s.ros.remaps,
        params: s.params,
        model,
        domain: s.domain,
        use_sim_time: s.use_sim_time,
        tick: Duration::from_millis(50),
        fault: injected_fault()?,
        autostart: args.autostart,
    };
    let runtime = hexnav::ros::dds::runtime()?;
    let duration = args.duration;
    let summary = runtime.block_on(async move {
        let shutdown = async move {
            let timer = async {
                match duration {
                    Some(d) => tokio::time::sleep(Duration::from_secs_f64(d.max(0.0))).await,
                    None => std::future::pending::<()>().await,
                }
            };
            tokio::select! {
                why = stop_signal() => tracing::info!("{why}: shutting down"),
                _ = timer => tracing::info!("--duration reached: shutting down"),
            }
        };
        node::run(config, shutdown).await
    })?;
    runtime.shutdown_timeout(Duration::from_secs(2));
    let panicked = summary.panicked;
    if args.json {
        emit(&serde_json::to_string_pretty(&summary)?)?;
    } else {
        let received: u64 = summary.received.values().sum();
        let malformed: usize = summary.malformed.values().map(|e| e.count).sum();
        let published: u64 = summary.published.values().sum();
        emit(&format!(
            "hexnav run: {received} messages in ({malformed} malformed, {} clouds superseded), {} plans, {published} messages out; final state {}",
            summary.clouds_superseded, summary.plans, summary.final_state
        ))?;
        if let (Some(p50), Some(p99)) = (summary.latency_ms_p50, summary.latency_ms_p99) {
            emit(&format!(
                "cloud -> plan latency: p50 {p50:.1} ms, p99 {p99:.1} ms over {} plans",
                summary.latency_samples
            ))?;
        }
    }
    if panicked {
        anyhow::bail!(
            "the Navigator failed ({}); a stop was published",
            summary.faults.last().map_or("a panic", String::as_str)
        );
    }
    Ok(())
}

/// The fault `HEXNAV_FAULT` asks to inject into the Navigator's thread,
/// for the tests of its supervision: `panic-after-first-plan` or
/// `stall-after-first-plan:SECONDS`. Unset in use.
fn injected_fault() -> anyhow::Result<Option<node::Fault>> {
    match std::env::var("HEXNAV_FAULT") {
        Ok(v) if !v.is_empty() => {
            let fault = v
                .parse()
                .map_err(|e| CliError::Usage(format!("HEXNAV_FAULT: {e}")))?;
            tracing::warn!("HEXNAV_FAULT: injecting {fault:?}");
            Ok(Some(fault))
        }
        _ => Ok(None),
    }
}

/// Completes on Ctrl-C ("interrupted") or SIGTERM ("terminated"), as a
/// launch system stops a node.
pub(super) async fn stop_signal() -> &'static str {
    let term = async {
        #[cfg(unix)]
        {
            match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
                Ok(mut s) => {
                    s.recv().await;
                }
                Err(_) => std::future::pending::<()>().await,
            }
        }
        #[cfg(not(unix))]
        std::future::pending::<()>().await
    };
    tokio::select! {
        _ = tokio::signal::ctrl_c() => "interrupted",
        _ = term => "terminated",
    }
}
