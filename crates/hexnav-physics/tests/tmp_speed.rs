use hexnav_msgs::hexnav_msgs::GaitCommand;
use hexnav_physics::gait::GaitParams;
use hexnav_physics::ground::{Ground, HeightField};
use hexnav_physics::hexapod::Hexapod;
use hexnav_physics::robot::RobotSpec;
#[test]
fn speed() {
    let g = Ground::new(
        HeightField::from_fn([-8.03, -7.97], [16.0, 16.0], 0.05, |x, y| {
            0.05 * (x * 1.3).sin() * (y * 0.7).cos()
        })
        .unwrap(),
    );
    let mut r = Hexapod::new(
        &g,
        RobotSpec::default(),
        GaitParams::default(),
        [0.0, 0.0, 0.0],
    )
    .unwrap();
    let c = GaitCommand {
        direction: 0,
        gait: 1,
        direction_in_body_rad: 0.3,
        step_length_m: 0.2,
        step_height_m: 0.2,
        rise_m: 0.2,
        cycles: 40,
        distance_m: 8.0,
    };
    r.set_plan(&[c]);
    let t = std::time::Instant::now();
    let n = 240 * 10;
    for _ in 0..n {
        r.step();
    }
    let el = t.elapsed().as_secs_f64();
    println!(
        "SPEED {:.3} ms/step, {:.1}x real time, x {:.2}",
        el * 1e3 / n as f64,
        10.0 / el,
        r.state().position[0]
    );
}
