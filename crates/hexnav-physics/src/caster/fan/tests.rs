//! The fan's tests: each beam of a fan against the same ray cast alone,
//! and a scan against its fans on any number of threads.

use std::f64::consts::PI;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::caster::tests::{
    dot, nudged, random_blocks, random_field, random_origin, same, unit, RANGE_M,
};
use crate::caster::{GroundCaster, RayHit};
use crate::ground::Ground;

/// Distances within `tol` and normals within `tol` of each other.
fn close(a: Option<RayHit>, b: Option<RayHit>, tol: f64) -> bool {
    match (a, b) {
        (None, None) => true,
        (Some(a), Some(b)) => {
            let dn = [0, 1, 2].map(|k| a.normal[k] - b.normal[k]);
            (a.distance_m - b.distance_m).abs() <= tol && dot(dn, dn).sqrt() <= tol
        }
        _ => false,
    }
}

/// Elevations for a fan: a lidar's, random ascending ones (some steeper
/// than a fan takes, some repeated), or in no order.
fn random_elevations(rng: &mut impl Rng) -> Vec<f64> {
    let n = rng.random_range(1..40);
    let mut e: Vec<f64> = match rng.random_range(0..4) {
        0 => (0..16)
            .map(|b| (-15.0 + 2.0 * f64::from(b)).to_radians())
            .collect(),
        1 => (0..n).map(|_| rng.random_range(-1.56..1.56)).collect(),
        _ => (0..n).map(|_| rng.random_range(-0.8..0.3)).collect(),
    };
    if rng.random_bool(0.8) {
        e.sort_by(f64::total_cmp);
    }
    if e.len() > 3 && rng.random_bool(0.2) {
        e[2] = e[1];
    }
    e
}

#[test]
fn a_fan_of_beams_hits_where_each_beam_cast_alone_does() {
    let mut rng = ChaCha8Rng::seed_from_u64(61);
    let (mut beams, mut hits, mut on_boxes, mut ties) = (0, 0, 0, 0);
    for kind in 0..4 {
        let mut ground = Ground::new(random_field(60 + u64::from(kind), kind, [80, 70], 0.05));
        ground.blocks = random_blocks(&mut rng, &ground.field, [20, 40, 5, 60][kind as usize]);
        let caster = GroundCaster::new(&ground);
        for _ in 0..400 {
            let origin = random_origin(&mut rng, &ground);
            let a = if rng.random_bool(0.2) {
                f64::from(rng.random_range(0..8u8)) * PI / 4.0
            } else {
                rng.random_range(0.0..2.0 * PI)
            };
            let heading = [a.cos(), a.sin()].map(|v| v * rng.random_range(0.5..3.0));
            let elevations = random_elevations(&mut rng);
            let mut out = vec![None; elevations.len()];
            caster.cast_fan(origin, heading, &elevations, RANGE_M, &mut out);
            let h = unit([heading[0], heading[1], 0.0]);
            for (e, fan) in elevations.iter().zip(&out) {
                let d = [e.cos() * h[0], e.cos() * h[1], e.sin()];
                let alone = caster.cast_ray(origin, d, RANGE_M);
                beams += 1;
                hits += usize::from(fan.is_some());
                if let Some(f) = fan {
                    let p = [0, 1, 2].map(|k| origin[k] + f.distance_m * d[k]);
                    let over = ground.field.height_at(p[0], p[1]);
                    on_boxes += usize::from(over.is_none_or(|z| p[2] > z + 1e-6));
                }
                if close(*fan, alone, 1e-9) {
                    continue;
                }
                // Only where a ray 1e-5 m away would see what the fan saw.
                let tie = nudged(origin).any(|p| same(d, caster.cast_ray(p, d, RANGE_M), *fan));
                assert!(tie, "{origin:?} {d:?}: fan {fan:?}, alone {alone:?}");
                ties += 1;
            }
        }
    }
    println!("{beams} beams, {hits} hits ({on_boxes} on boxes), {ties} ties");
    assert!(
        hits > beams / 4 && on_boxes > hits / 20,
        "{hits} {on_boxes} of {beams}"
    );
    assert!(ties <= beams / 1000, "{ties} of {beams}");
}

#[test]
fn a_scan_is_its_fans_on_any_number_of_threads() {
    let mut ground = Ground::new(random_field(70, 0, [240, 240], 0.05));
    let mut rng = ChaCha8Rng::seed_from_u64(71);
    ground.blocks = random_blocks(&mut rng, &ground.field, 20);
    let caster = GroundCaster::new(&ground);
    let [x0, y0, x1, y1] = ground.field.bounds();
    let (x, y) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let origin = [x, y, ground.height_at(x, y).expect("inside") + 0.5];
    let headings: Vec<[f64; 2]> = (0..360)
        .map(|a| (f64::from(a) * PI / 180.0).sin_cos())
        .map(|(s, c)| [c, s])
        .collect();
    let elevations: Vec<f64> = (0..16)
        .map(|b| (-15.0 + 2.0 * f64::from(b)).to_radians())
        .collect();
    let mut fans = vec![None; headings.len() * 16];
    for (h, out) in headings.iter().zip(fans.chunks_mut(16)) {
        caster.cast_fan(origin, *h, &elevations, RANGE_M, out);
    }
    assert!(fans.iter().flatten().count() > headings.len() * 5);
    let mut out = vec![None; 2];
    for threads in [0, 1, 2, 5] {
        caster.cast_scan(origin, &headings, &elevations, RANGE_M, threads, &mut out);
        assert_eq!(out, fans, "{threads} threads");
    }
    // Short slots, no beams, a heading of no length, a NaN origin.
    let mut three = [Some(RayHit {
        distance_m: 1.0,
        normal: [0.0; 3],
    }); 3];
    caster.cast_fan(origin, [1.0, 0.0], &elevations, RANGE_M, &mut three);
    assert_eq!(three[..], fans[..3]);
    caster.cast_scan(origin, &headings, &[], RANGE_M, 2, &mut out);
    assert!(out.is_empty());
    caster.cast_fan(origin, [0.0, 0.0], &elevations, RANGE_M, &mut three);
    assert_eq!(three, [None; 3]);
    caster.cast_fan(
        [f64::NAN, 0.0, 0.0],
        [1.0, 0.0],
        &elevations,
        RANGE_M,
        &mut three,
    );
    assert_eq!(three, [None; 3]);
    // Out of order (a NaN is in no order), each beam is cast alone: the
    // NaN misses, the others hit as in the fan.
    let odd = [elevations[0], f64::NAN, elevations[1]];
    caster.cast_fan(origin, [1.0, 0.0], &odd, RANGE_M, &mut three);
    assert!(close(three[0], fans[0], 1e-9) && close(three[2], fans[1], 1e-9));
    assert_eq!(three[1], None);
    // An endless range, a long heading: the same hits.
    caster.cast_fan(
        origin,
        [1e300, 0.0],
        &elevations[..3],
        f64::INFINITY,
        &mut three,
    );
    assert_eq!(three[..], fans[..3]);
}
