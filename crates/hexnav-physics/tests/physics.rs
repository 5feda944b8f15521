//! The physics checked against physical expectations, not against the
//! planner: a robot that stands still stays put, walks its step length per
//! cycle on flat ground in every direction and gait, climbs a riser just
//! within its feet's reach and not one just beyond, slides where a slope
//! gets too steep for its feet, and stands on the ground the rest of the
//! project sees (`Ground::height_at`).

use hexnav_msgs::hexnav_msgs::GaitCommand;
use hexnav_physics::gait::GaitParams;
use hexnav_physics::ground::{Block, Ground, HeightField};
use hexnav_physics::hexapod::{Fall, Hexapod};
use hexnav_physics::robot::{RobotSpec, LEGS};

/// The paper's gaits: step length, step height, rise [m].
const GAITS: [(f32, f32, f32); 3] = [(0.1, 0.3, 0.3), (0.2, 0.2, 0.2), (0.3, 0.1, 0.1)];

fn field(f: impl Fn(f64, f64) -> f64) -> Ground {
    Ground::new(HeightField::from_fn([-6.03, -5.97], [12.0, 12.0], 0.05, f).unwrap())
}

fn command(direction_rad: f64, gait: usize, cycles: u32) -> GaitCommand {
    let (l, h, r) = GAITS[gait];
    GaitCommand {
        direction: 0,
        gait: gait as u8,
        direction_in_body_rad: direction_rad as f32,
        step_length_m: l,
        step_height_m: h,
        rise_m: r,
        cycles,
        distance_m: l * cycles as f32,
    }
}

fn robot(ground: &Ground, start: [f64; 3]) -> Hexapod {
    Hexapod::new(ground, RobotSpec::default(), GaitParams::default(), start).unwrap()
}

/// Walks `c` to its end (or `limit_s`, or a fall), then stands 0.5 s.
fn walk(ground: &Ground, start: [f64; 3], c: GaitCommand, limit_s: f64) -> (Hexapod, [f64; 3]) {
    let mut r = robot(ground, start);
    let p0 = r.state().position;
    r.set_plan(&[c]);
    let t0 = r.state().time_s;
    while !r.idle() && r.state().time_s < t0 + limit_s && r.fall().is_none() {
        r.step();
    }
    let t = r.state().time_s;
    r.run_until(t + 0.5);
    (r, p0)
}

#[test]
fn standing_still_does_not_drift() {
    let ground = field(|_, _| 0.0);
    let mut r = robot(&ground, [0.3, -0.2, 0.7]);
    let t = r.state().time_s;
    r.run_until(t + 0.5);
    let p0 = r.state().position;
    r.run_until(t + 5.5);
    let s = r.state();
    let drift = (s.position[0] - p0[0]).hypot(s.position[1] - p0[1]);
    println!(
        "standing 5 s: drift {drift:.4} m, dz {:.4} m",
        s.position[2] - p0[2]
    );
    assert!(drift < 0.01, "drifted {drift} m");
    assert!((s.position[2] - p0[2]).abs() < 0.005);
    assert!(s.tilt_rad() < 0.5f64.to_radians(), "tilt {}", s.tilt_rad());
    assert!(s.contacts.iter().all(|&c| c), "{:?}", s.contacts);
    // Standing height as built: 0.35 m over the ground, and the preload's
    // centimetre.
    let built = RobotSpec::default().standing_height() + GaitParams::default().preload_m;
    assert!(
        (s.position[2] - built).abs() < 0.01,
        "standing at {}",
        s.position[2]
    );
    assert_eq!(r.fall(), None);
}

#[test]
#[allow(clippy::needless_range_loop)]
fn each_gait_walks_its_step_length_per_cycle_in_every_direction() {
    let ground = field(|_, _| 0.0);
    let cycles = 4;
    let mut worst = 0.0f64;
    for gait in 0..3 {
        for d in 0..8 {
            let dir = d as f64 * std::f64::consts::FRAC_PI_4;
            let (r, p0) = walk(&ground, [0.0, 0.0, 0.4], command(dir, gait, cycles), 20.0);
            let p = r.state().position;
            // The body's heading was 0.4 rad: directions are in its frame.
            let world = dir + 0.4;
            let (dx, dy) = (p[0] - p0[0], p[1] - p0[1]);
            let along = dx * world.cos() + dy * world.sin();
            let across = -dx * world.sin() + dy * world.cos();
            let want = GAITS[gait].0 as f64 * cycles as f64;
            let err = (along - want).abs() / want;
            worst = worst.max(err);
            println!("gait {gait} direction {d}: {along:.3} m of {want:.3} ({:+.1}%), {across:+.3} m across", 100.0 * (along / want - 1.0));
            assert!(err < 0.10, "gait {gait} direction {d}: {along} m of {want}");
            assert!(
                across.abs() < 0.1 * want,
                "gait {gait} direction {d}: {across} m across"
            );
            assert_eq!(r.fall(), None);
        }
    }
    println!("worst step-length error {:.1}%", 100.0 * worst);
}

/// Walks 2.4 m of `gait` at a riser of `height` 0.9 m ahead: whether
/// every foot ended on top, the body's rise, and how it fell.
fn at_riser(gait: usize, height: f64) -> (bool, f64, Option<Fall>) {
    let mut ground = field(|_, _| 0.0);
    ground
        .blocks
        .push(Block::aabb([0.9, -3.0, -0.5], [5.0, 3.0, height]));
    let cycles = (2.4 / GAITS[gait].0) as u32;
    let (r, p0) = walk(&ground, [0.0, 0.0, 0.0], command(0.0, gait, cycles), 40.0);
    let s = r.state();
    let on_top = s.feet.iter().all(|f| f[0] > 0.92 && f[2] > height);
    let rise = s.position[2] - p0[2];
    println!(
        "gait {gait}, riser {height:.2} m: body at x {:.2} m, rise {rise:.3} m, every foot on top: {on_top}, {:?}",
        s.position[0],
        r.fall()
    );
    (on_top, rise, r.fall())
}

#[test]
fn a_riser_within_the_feet_reach_is_climbed_and_one_beyond_is_not() {
    // Step height 0.1 m (gait 2) and 0.3 m (gait 0): a riser within the
    // foot's reach is climbed (the whole body ends up on top), one beyond
    // it is not. The reach is the lift and a little more (the 2 cm ball
    // rides over an edge near its centre's height): in the README's sweep
    // the 0.1 m step climbs 0.14 m and not 0.16 m, the 0.3 m step 0.28 m;
    // 0.30 and 0.32 m tip it over, 0.34 m and more stop it.
    for (gait, below, above) in [(2, 0.12, 0.18), (0, 0.24, 0.36)] {
        let (on_top, rise, fall) = at_riser(gait, below);
        assert!(
            on_top && (rise - below).abs() < 0.05 && fall.is_none(),
            "gait {gait} at {below} m"
        );
        let (on_top, _, _) = at_riser(gait, above);
        assert!(!on_top, "gait {gait} climbed {above} m");
    }
}

#[test]
fn walking_up_a_slope_slips_more_as_it_steepens() {
    let mut progress = Vec::new();
    for deg in [10.0f64, 20.0, 30.0, 40.0] {
        let tan = deg.to_radians().tan();
        let ground = field(|x, _| (x - 0.8).max(0.0) * tan);
        let c = command(0.0, 1, 12);
        let (r, p0) = walk(&ground, [0.0, 0.0, 0.0], c, 30.0);
        let p = r.state().position;
        let done = (p[0] - p0[0]) / c.distance_m as f64;
        println!(
            "slope {deg:>2} deg: {:.0}% of the commanded distance, {:?}",
            100.0 * done,
            r.fall()
        );
        progress.push((deg, done, r.fall()));
    }
    // Gentle ground is walked; the steepest slides or tips it.
    assert!(progress[0].1 > 0.85, "{progress:?}");
    assert!(
        progress[3].1 < 0.5 || progress[3].2.is_some(),
        "{progress:?}"
    );
    assert!(
        progress.windows(2).all(|w| w[1].1 <= w[0].1 + 0.03),
        "{progress:?}"
    );
}

#[test]
fn feet_stand_on_the_ground_every_other_part_sees() {
    // Uneven, sloped, not aligned with anything: the physics' height field
    // is the same surface as `Ground::height_at`.
    let ground = field(|x, y| 0.08 * x - 0.05 * y + 0.04 * (2.3 * x).sin() * (1.7 * y).cos());
    // Standing as built, a foot over a hollow hangs in the air; after a
    // walk every foot came down until it touched.
    let (r, _) = walk(&ground, [0.37, -0.61, 1.1], command(0.3, 1, 2), 10.0);
    let s = r.state();
    let radius = RobotSpec::default().foot_radius_m;
    for l in 0..LEGS {
        let f = s.feet[l];
        let under = ground.height_at(f[0], f[1]).unwrap();
        assert!(s.contacts[l], "foot {l} in the air");
        // The ball's centre over the ground under it: its radius, more on
        // a slope or where the foot rests on a bump's flank beside it.
        let gap = f[2] - under;
        println!("foot {l}: centre {gap:.4} m over the ground");
        assert!(
            gap > 0.9 * radius && gap < radius + 0.004,
            "foot {l}: {gap} m over the ground"
        );
    }
}
