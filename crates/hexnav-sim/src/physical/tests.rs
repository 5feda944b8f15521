use super::*;
use hexnav_physics::scenes::{Family, Scene};

fn model() -> CapabilityModel {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../params/capability-hexapod.safetensors"
    );
    CapabilityModel::from_safetensors(&std::fs::read(path).unwrap()).unwrap()
}

fn bytes(m: &SimMessage) -> Vec<u8> {
    use hexnav_msgs::encode;
    match m {
        SimMessage::Cloud(c) => encode(c),
        SimMessage::Odometry(o) | SimMessage::GroundTruth(o) => encode(o.as_ref()),
        SimMessage::Tf(t) | SimMessage::TfStatic(t) => encode(t),
        SimMessage::Goal(g) => encode(g),
        SimMessage::JointState(j) => encode(j.as_ref()),
        SimMessage::FootContacts(c) => encode(c),
        SimMessage::Nav(Output::GaitPlan(p)) => encode(p),
        SimMessage::Nav(Output::Path(p)) => encode(p),
        SimMessage::Nav(Output::HeightMap(p)) => encode(p),
        SimMessage::Nav(Output::Status(p)) => encode(p),
        SimMessage::Nav(_) => Vec::new(),
    }
}

/// Every message of the first `seconds` of a run: (log time, its kind and
/// bytes).
fn run(params: PhysicalParams, seconds: f64) -> (Vec<(u64, String)>, PhysicalSummary) {
    let scene = Scene::generate(Family::Hills, 3).unwrap();
    let mut nav = Params::default();
    describe_robot(&mut nav, &params);
    let mut sim = PhysicalSim::new(scene, params, nav, model(), 3).unwrap();
    let mut log = Vec::new();
    while sim.time_s() < seconds && sim.outcome().is_none() {
        let mut messages = sim.step();
        if sim.time_s() >= seconds {
            messages.extend(sim.finish());
        }
        for m in messages {
            let kind = match &m.message {
                SimMessage::Nav(Output::GaitPlan(p)) => format!("plan {:?}", p.commands),
                SimMessage::Cloud(_) => "cloud".to_string(),
                other => format!("{:?}", std::mem::discriminant(other)),
            };
            // Every message whole, as it goes into a bag.
            log.push((m.log_time_ns, format!("{kind} {:x?}", bytes(&m.message))));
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
    // The planning thread hands back each cloud with its answer, a latency
    // later: the same messages at the same log times, in another order.
    let sorted = |mut v: Vec<(u64, String)>| {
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
