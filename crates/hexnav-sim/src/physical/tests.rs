use super::*;
use hexnav_physics::scenes::{Family, Scene};

fn model() -> CapabilityModel {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../params/capability-hexapod.safetensors"
    );
    CapabilityModel::from_safetensors(&std::fs::read(path).unwrap()).unwrap()
}

/// Every message of the first `seconds` of a run: (log time, kind).
fn run(params: PhysicalParams, seconds: f64) -> (Vec<(u64, String)>, PhysicalSummary) {
    let scene = Scene::generate(Family::Hills, 3).unwrap();
    let mut nav = Params::default();
    describe_robot(&mut nav, &params);
    let mut sim = PhysicalSim::new(scene, params, nav, model(), 3).unwrap();
    let mut log = Vec::new();
    while sim.time_s() < seconds && sim.outcome().is_none() {
        for m in sim.step() {
            let kind = match &m.message {
                SimMessage::Nav(Output::GaitPlan(p)) => format!("plan {:?}", p.commands),
                SimMessage::Cloud(c) => format!("cloud {}", c.width),
                SimMessage::Odometry(o) => format!("odom {:.6}", o.pose.pose.position.x),
                other => format!("{:?}", std::mem::discriminant(other)),
            };
            log.push((m.log_time_ns, kind));
        }
    }
    (log, sim.summary())
}

#[test]
fn the_planning_thread_gives_the_same_run() {
    let inline = run(PhysicalParams::default(), 4.0);
    let threaded = run(
        PhysicalParams {
            planning_thread: true,
            lidar_threads: 2,
            ..PhysicalParams::default()
        },
        4.0,
    );
    assert!(
        inline.0.iter().any(|(_, k)| k.starts_with("plan")),
        "no plan in 4 s"
    );
    // The planning thread hands back each cloud with its answer: the same
    // messages at the same log times, in a different order within a step.
    // (The last answers are still on their way when the runs stop.)
    let sorted = |mut v: Vec<(u64, String)>| {
        v.retain(|(t, _)| *t < START_NS + 3_500_000_000);
        v.sort();
        v
    };
    assert_eq!(sorted(inline.0), sorted(threaded.0));
    assert_eq!(inline.1.walked_m, threaded.1.walked_m);
}

#[test]
fn plans_reach_the_robot_after_the_planning_latency() {
    let latency = 0.25;
    let (log, _) = run(
        PhysicalParams {
            planning_latency_s: latency,
            ..PhysicalParams::default()
        },
        3.0,
    );
    // The goal goes out at the start; nothing the Navigator answers comes
    // back sooner than the latency after it.
    let first_plan = log.iter().find(|(_, k)| k.starts_with("plan")).unwrap().0;
    let waited = (first_plan - START_NS) as f64 / 1e9;
    assert!(
        waited >= latency - 1e-6 && waited < latency + 0.2,
        "plan {waited} s after the goal"
    );
}
