use hexnav_core::capability::CapabilityModel;
use hexnav_nav::navigator::Output;
use hexnav_nav::params::Params;
use hexnav_physics::scenes::{Family, Scene};
use hexnav_sim::closed_loop::SimMessage;
use hexnav_sim::physical::{describe_robot, PhysicalParams, PhysicalSim};
#[test]
fn fall() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../params/capability-hexapod.safetensors"
    );
    let model = CapabilityModel::from_safetensors(&std::fs::read(path).unwrap()).unwrap();
    let scene = Scene::generate(Family::Stairs, 0).unwrap();
    println!("{}", scene.description);
    let params = PhysicalParams::default();
    let mut nav = Params::default();
    describe_robot(&mut nav, &params);
    let mut sim = PhysicalSim::new(scene.clone(), params, nav, model, 0).unwrap();
    let mut k = 0;
    let mut last_cmd = String::new();
    while sim.outcome().is_none() {
        for m in sim.step() {
            if let SimMessage::Nav(Output::GaitPlan(p)) = &m.message {
                last_cmd = p
                    .commands
                    .iter()
                    .take(3)
                    .map(|c| {
                        format!(
                            "g{} d{:.2} {:.1}m",
                            c.gait, c.direction_in_body_rad, c.distance_m
                        )
                    })
                    .collect::<Vec<_>>()
                    .join(", ");
            }
        }
        k += 1;
        if k % 60 == 0 && sim.time_s() > 5.0 {
            let s = sim.robot().state();
            let g = scene
                .ground
                .height_at(s.position[0], s.position[1])
                .unwrap_or(0.0);
            println!("t {:.2} pos ({:.2},{:.2}) z-ground {:.2} rpy ({:.0},{:.0},{:.0}) feet {:?} touch {:?} gaps {:?} body {} link {} cmd [{}]", sim.time_s(), s.position[0], s.position[1], s.position[2]-g, s.rpy[0].to_degrees(), s.rpy[1].to_degrees(), s.rpy[2].to_degrees(), s.contacts.map(|c| c as u8), s.foot_touches.map(|c| c as u8), s.feet.map(|f| ((f[2] - scene.ground.height_at(f[0], f[1]).unwrap_or(0.0)) * 100.0).round() as i32), s.body_contact, s.link_contact, last_cmd);
        }
    }
    println!("{:?}", sim.summary().outcome);
}
