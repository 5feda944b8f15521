use hexnav_msgs::hexnav_msgs::GaitCommand;
use hexnav_physics::gait::GaitParams;
use hexnav_physics::ground::{Block, Ground, HeightField};
use hexnav_physics::hexapod::Hexapod;
use hexnav_physics::robot::RobotSpec;
#[test]
fn diag() {
    let mut g =
        Ground::new(HeightField::from_fn([-6.03, -5.97], [12.0, 12.0], 0.05, |_, _| 0.0).unwrap());
    g.blocks
        .push(Block::aabb([0.9, -3.0, -0.5], [5.0, 3.0, 0.16]));
    let mut r = Hexapod::new(
        &g,
        RobotSpec::default(),
        GaitParams::default(),
        [0.0, 0.0, 0.0],
    )
    .unwrap();
    let c = GaitCommand {
        direction: 0,
        gait: 2,
        direction_in_body_rad: 0.0,
        step_length_m: 0.3,
        step_height_m: 0.1,
        rise_m: 0.1,
        cycles: 8,
        distance_m: 2.4,
    };
    r.set_plan(&[c]);
    let mut k = 0;
    while !r.idle() && r.state().time_s < 12.0 {
        r.step();
        k += 1;
        let s = r.state();
        if k % 12 == 0 && s.position[0] > 0.3 && s.feet[0][2] < 0.3 {
            println!("t {:.2} body x {:.3} z {:.3} pitch {:.1} foot0 {:.3?} c {:?} t {:?} link {} stats {:?}", s.time_s, s.position[0], s.position[2], s.rpy[1].to_degrees(), s.feet[0], s.contacts.map(|c| c as u8), s.foot_touches.map(|c| c as u8), s.link_contact, r.gait_stats());
        }
    }
}
