//! The live node on loopback DDS: latency from a cloud's arrival to the
//! publication of the plan made on it, over 1,000 clouds at 10 Hz on the
//! default 200 x 200 grid, replanning on every cloud
//! (`planner.replan_period_s: 0`). Also discovery to first plan, and how
//! long after the odometry stops the node says "stale input".
//!
//! The inputs are the simulator's: `stairs`, its 16-beam lidar (28,800
//! points a scan) and 50 Hz odometry, generated first and then published
//! in real time, restamped, looping if more clouds are asked for than were
//! generated. The node and the publisher are two participants of one
//! process, 127.0.0.1 only, on domain 91.
//!
//! ```text
//! cargo bench --bench live                        # 1,000 clouds (about 2 min)
//! HEXNAV_LIVE_CLOUDS=200 cargo bench --bench live # a shorter run
//! HEXNAV_SOAK_S=3600 HEXNAV_LIVE_POINTS=100000 HEXNAV_SOAK_OUT=DIR cargo bench --bench live
//!                                                 # the hour's soak: 100,000-point clouds, the goal
//!                                                 # moved every minute, RSS every 10 s into
//!                                                 # DIR/soak_rss.csv and DIR/soak_rss.png
//! ```
//! Not a criterion benchmark: the figures are a distribution over one long
//! run, printed at the end.

use hexnav::sim::closed_loop::block_robot_params;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use futures::StreamExt;
use hexnav::core::capability::CapabilityModel;
use hexnav::msgs::builtin_interfaces::Time;
use hexnav::msgs::geometry_msgs::PoseStamped;
use hexnav::msgs::hexnav_msgs::{GaitPlan, NavigatorStatus};
use hexnav::msgs::nav_msgs::Odometry;
use hexnav::msgs::sensor_msgs::PointCloud2;
use hexnav::msgs::tf2_msgs::TFMessage;
use hexnav::nav::params::Params;
use hexnav::ros::dds::{self, Domain};
use hexnav::ros::node::{self, NodeConfig};
use hexnav::sim::closed_loop::{Sim, SimMessage, SimParams};
use hexnav::sim::world::World;
use ros2_client::NodeOptions;

fn env_num(name: &str, default: f64) -> f64 {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// The soak's memory after a warm-up of a sixth of the run: its range and
/// its change from then to the end; the samples into HEXNAV_SOAK_OUT.
fn report_soak(rss: &[(f64, f64)]) {
    let end = rss.last().map_or(0.0, |s| s.0);
    let after: Vec<f64> = rss
        .iter()
        .filter(|s| s.0 >= end / 6.0)
        .map(|s| s.1)
        .collect();
    if let (Some(first), Some(last)) = (after.first(), after.last()) {
        let lo = after.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = after.iter().copied().fold(0.0, f64::max);
        println!(
            "  soak: after {:.0} s of warm-up RSS {first:.0} -> {last:.0} MB ({:+.1}%), range {lo:.0}..{hi:.0} MB over {} samples",
            end / 6.0,
            100.0 * (last / first - 1.0),
            after.len()
        );
    }
    let Some(dir) = std::env::var_os("HEXNAV_SOAK_OUT") else {
        return;
    };
    let dir = PathBuf::from(dir);
    let csv: String = std::iter::once("seconds,rss_mb\n".to_string())
        .chain(rss.iter().map(|(t, m)| format!("{t:.1},{m:.1}\n")))
        .collect();
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("soak_rss.csv"), csv).unwrap();
    let minutes: Vec<(f64, f64)> = rss.iter().map(|(t, m)| (t / 60.0, *m)).collect();
    let png = hexnav::plot::series_png(
        &minutes,
        "hexnav run: resident memory over the soak (100,000-point clouds at 10 Hz)",
        "minutes",
        "RSS [MB]",
    )
    .unwrap();
    png.save(dir.join("soak_rss.png")).unwrap();
    println!("  wrote {}", dir.join("soak_rss.png").display());
}

fn rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

/// One lidar period of inputs: the cloud and the odometry after it.
struct Period {
    cloud: PointCloud2,
    odom: Vec<Odometry>,
}

fn generate(periods: usize, points: f64) -> (Vec<Period>, TFMessage, PoseStamped) {
    let weights =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("params/capability-hexapod.safetensors");
    let model = CapabilityModel::from_safetensors(&std::fs::read(weights).unwrap()).unwrap();
    let mut sp = SimParams::default();
    let beams = sp.lidar.beams as f64;
    sp.lidar.azimuth_step_deg = 360.0 * beams / points;
    let mut world = World::stairs();
    world.time_limit_s = 1e9;
    let mut sim = Sim::new(world, sp, block_robot_params(), model, 0).unwrap();
    let mut out: Vec<Period> = Vec::new();
    let mut tf_static = None;
    let mut goal = None;
    while out.len() < periods && sim.outcome().is_none() {
        for m in sim.step() {
            match m.message {
                SimMessage::Cloud(c) => out.push(Period {
                    cloud: c,
                    odom: Vec::new(),
                }),
                SimMessage::Odometry(o) => {
                    if let Some(p) = out.last_mut() {
                        p.odom.push(*o)
                    }
                }
                SimMessage::TfStatic(t) => tf_static = Some(t),
                SimMessage::Goal(g) => goal = Some(g),
                _ => {}
            }
        }
    }
    (out, tf_static.expect("tf_static"), goal.expect("goal"))
}

fn now_time() -> Time {
    Time::from_nanos(hexnav::ros::system_now_ns())
}

fn main() {
    // `cargo bench` passes --bench; `cargo test --benches` passes nothing
    // useful either way: a short run then.
    let testing = !std::env::args().any(|a| a == "--bench");
    let soak_s = env_num("HEXNAV_SOAK_S", 0.0);
    let clouds = if soak_s > 0.0 {
        (soak_s * 10.0) as usize
    } else if testing {
        20
    } else {
        env_num("HEXNAV_LIVE_CLOUDS", 1000.0) as usize
    };
    let points = env_num("HEXNAV_LIVE_POINTS", 28_800.0);
    let generated = clouds.min(if points > 50_000.0 { 100 } else { 300 });
    eprintln!("generating {generated} lidar periods of stairs ({points:.0} points a cloud) ...");
    let (periods, tf_static, goal) = generate(generated, points);
    let cloud_points = periods[0].cloud.width as usize * periods[0].cloud.height as usize;

    let weights =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("params/capability-hexapod.safetensors");
    let model = CapabilityModel::from_safetensors(&std::fs::read(weights).unwrap()).unwrap();
    let mut params = Params::default();
    params.planner.replan_period_s = 0.0;
    let domain = Domain::loopback(91);
    let odom_timeout = params.timeouts.odom_s;
    let config = NodeConfig {
        name: "hexnav".into(),
        namespace: "/".into(),
        remaps: Vec::new(),
        params,
        model,
        domain,
        use_sim_time: false,
        tick: Duration::from_millis(50),
        fault: None,
        autostart: true,
    };
    let runtime = dds::runtime().unwrap();
    runtime.block_on(async move {
        let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
        let node_task = tokio::spawn(node::run(config, async {
            let _ = stop_rx.await;
        }));
        let started = Instant::now();
        let mut peer = dds::node(domain, "/", "hexnav_bench_robot", NodeOptions::new()).unwrap();
        let spinning = dds::Spinning::start(&mut peer).unwrap();
        let cloud_t = dds::topic::<PointCloud2>(&peer, "/points", &dds::sensor_data()).unwrap();
        let odom_t = dds::topic::<Odometry>(&peer, "/odom", &dds::reliable(50)).unwrap();
        let tfs_t = dds::topic::<TFMessage>(&peer, "/tf_static", &dds::latched(1)).unwrap();
        let goal_t = dds::topic::<PoseStamped>(&peer, "/goal_pose", &dds::latched(1)).unwrap();
        let gait_t = dds::topic::<GaitPlan>(&peer, "/hexnav/gait_plan", &dds::latched(1)).unwrap();
        let status_t =
            dds::topic::<NavigatorStatus>(&peer, "/hexnav/status", &dds::reliable(100)).unwrap();
        let cloud_p = peer.create_publisher::<PointCloud2>(&cloud_t, None).unwrap();
        let odom_p = peer.create_publisher::<Odometry>(&odom_t, None).unwrap();
        let tfs_p = peer.create_publisher::<TFMessage>(&tfs_t, None).unwrap();
        let goal_p = peer.create_publisher::<PoseStamped>(&goal_t, None).unwrap();
        let gait_s = peer
            .create_subscription::<GaitPlan>(&gait_t, Some(dds::latched(1000)))
            .unwrap();
        let status_s = peer
            .create_subscription::<NavigatorStatus>(&status_t, None)
            .unwrap();
        let plans_received = Arc::new(AtomicU64::new(0));
        let first_plan_ms = Arc::new(AtomicU64::new(u64::MAX));
        let stale_at = Arc::new(std::sync::Mutex::new(None::<Instant>));
        let planning_ms = Arc::new(std::sync::Mutex::new(Vec::<f64>::new()));
        let odom_stopped = Arc::new(std::sync::Mutex::new(None::<Instant>));

        let mut tf = tf_static.clone();
        for t in &mut tf.transforms {
            t.header.stamp = now_time();
        }
        let _ = tfs_p.publish(tf);
        let mut g = goal.clone();
        g.header.stamp = now_time();
        let _ = goal_p.publish(g);

        let listen = {
            let plans_received = Arc::clone(&plans_received);
            let first_plan_ms = Arc::clone(&first_plan_ms);
            let stale_at = Arc::clone(&stale_at);
            let odom_stopped = Arc::clone(&odom_stopped);
            let planning_ms = Arc::clone(&planning_ms);
            async move {
                let gs = gait_s.async_stream();
                let ss = status_s.async_stream();
                futures::pin_mut!(gs, ss);
                loop {
                    tokio::select! {
                        Some(Ok((p, _))) = gs.next() => {
                            if !p.commands.is_empty() {
                                plans_received.fetch_add(1, Ordering::Relaxed);
                                let ms = started.elapsed().as_millis() as u64;
                                first_plan_ms.fetch_min(ms, Ordering::Relaxed);
                            }
                        }
                        Some(Ok((s, _))) = ss.next() => {
                            if s.planning_time_ms > 0.0 {
                                planning_ms.lock().unwrap().push(s.planning_time_ms as f64);
                            }
                            if s.state == NavigatorStatus::STALE_INPUT
                                && odom_stopped.lock().unwrap().is_some()
                            {
                                stale_at.lock().unwrap().get_or_insert_with(Instant::now);
                                if s.reason.contains("odometry") {
                                    return;
                                }
                            }
                        }
                        else => return,
                    }
                }
            }
        };
        let listener = tokio::spawn(listen);

        let rss_start = rss_mb();
        eprintln!(
            "publishing {clouds} clouds of {cloud_points} points at 10 Hz (RSS {rss_start:.0} MB) ..."
        );
        let mut interval = tokio::time::interval(Duration::from_millis(20));
        interval.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        let mut sent = 0usize;
        let mut tick = 0usize;
        let mut rss: Vec<(f64, f64)> = vec![(0.0, rss_start)];
        let soak_started = Instant::now();
        while sent < clouds {
            interval.tick().await;
            let period = &periods[sent % periods.len()];
            let k = tick % 5;
            if k == 0 {
                let mut c = period.cloud.clone();
                c.header.stamp = now_time();
                let _ = cloud_p.publish(c);
            }
            if let Some(o) = period.odom.get(k) {
                let mut o = o.clone();
                o.header.stamp = now_time();
                let _ = odom_p.publish(o);
            }
            tick += 1;
            if tick % 5 == 0 {
                sent += 1;
            }
            if soak_s > 0.0 && sent % 100 == 0 && k == 4 {
                rss.push((soak_started.elapsed().as_secs_f64(), rss_mb()));
                if sent % 600 == 0 {
                    eprintln!("  {sent} clouds, RSS {:.0} MB", rss_mb());
                    // A new goal every minute: 1 m to the side and back.
                    let mut g = goal.clone();
                    g.pose.position.y += if sent % 1200 == 0 { 0.0 } else { 1.0 };
                    g.header.stamp = now_time();
                    let _ = goal_p.publish(g);
                }
            }
        }
        let rss_end = rss_mb();
        // Odometry stops; clouds go on; the node must say "stale input".
        *odom_stopped.lock().unwrap() = Some(Instant::now());
        for _ in 0..20 {
            interval.tick().await;
            tick += 1;
            if tick % 5 == 0 {
                let mut c = periods[sent % periods.len()].cloud.clone();
                c.header.stamp = now_time();
                let _ = cloud_p.publish(c);
            }
        }
        tokio::time::sleep(Duration::from_millis(500)).await;
        let _ = tokio::time::timeout(Duration::from_secs(2), listener).await;
        let _ = stop_tx.send(());
        let summary = node_task.await.unwrap().unwrap();
        spinning.stop(&peer).await;

        let stopped = odom_stopped.lock().unwrap().unwrap();
        let stale = stale_at
            .lock()
            .unwrap()
            .map(|t| t.duration_since(stopped).as_secs_f64());
        let published = summary.published.get("/hexnav/gait_plan").copied().unwrap_or(0);
        println!("live node on loopback, {clouds} clouds of {cloud_points} points at 10 Hz, 200 x 200 grid, replanning on every cloud:");
        println!(
            "  cloud arrival -> plan published: p50 {:.1} ms, p99 {:.1} ms, max {:.1} ms over {} plans",
            summary.latency_ms_p50.unwrap_or(f64::NAN),
            summary.latency_ms_p99.unwrap_or(f64::NAN),
            summary.latency_ms_max.unwrap_or(f64::NAN),
            summary.latency_samples
        );
        let mut pm = planning_ms.lock().unwrap().clone();
        pm.sort_by(f64::total_cmp);
        if !pm.is_empty() {
            let q = |f: f64| pm[((pm.len() - 1) as f64 * f).round() as usize];
            println!(
                "  of which planning (the Navigator's own time, status.planning_time_ms): p50 {:.1} ms, p99 {:.1} ms",
                q(0.5),
                q(0.99)
            );
        }
        println!(
            "  clouds received {}, superseded before planning {}, plans {}",
            summary.received.get("/points").copied().unwrap_or(0),
            summary.clouds_superseded,
            summary.plans
        );
        println!(
            "  gait plans published {published} (the last one a stop), non-empty received {}",
            plans_received.load(Ordering::Relaxed)
        );
        let first = first_plan_ms.load(Ordering::Relaxed);
        println!(
            "  discovery to first plan: {}",
            if first == u64::MAX {
                "no plan".to_string()
            } else {
                format!("{:.2} s from the participants' creation", first as f64 / 1e3)
            }
        );
        println!(
            "  odometry stopped -> stale input: {} (timeout {odom_timeout} s)",
            stale.map_or("never".into(), |s| format!("{s:.2} s"))
        );
        println!("  RSS: {rss_start:.0} MB at start, {rss_end:.0} MB at the end");
        if soak_s > 0.0 {
            report_soak(&rss);
        }
    });
}
