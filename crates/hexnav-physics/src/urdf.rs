//! The robot as a URDF, so RViz and Foxglove draw it walking from the
//! recorded `/joint_states` and `/tf`.
//!
//! Links `base_link` (the body box) and, per leg `fl ml rl fr mr rr`,
//! `{leg}_coxa_link`, `{leg}_femur_link`, `{leg}_tibia_link` (capsules drawn
//! as cylinders along their x) and `{leg}_foot_link` (a sphere). Joints
//! `{leg}_coxa_joint` (about z, at the mount, its origin turned by the leg's
//! yaw), `{leg}_femur_joint` and `{leg}_tibia_joint` (about y: positive
//! pitches the link down), and a fixed `{leg}_foot_joint`: the angles of
//! [`crate::robot`], with the physics' joint limits, torque and speed
//! limits. The repository's `ros/hexnav_description/urdf/hexapod.urdf` is
//! this text for the default build (a test keeps the two equal).

use std::fmt::Write;

use crate::robot::{RobotSpec, JOINT_NAMES, LEGS, LEG_NAMES};

fn inertia_box(m: f64, [x, y, z]: [f64; 3]) -> [f64; 3] {
    [
        m * (y * y + z * z) / 12.0,
        m * (x * x + z * z) / 12.0,
        m * (x * x + y * y) / 12.0,
    ]
}

fn link(
    out: &mut String,
    name: &str,
    visual: &str,
    origin: [f64; 3],
    rpy_y: f64,
    mass: f64,
    inertia: [f64; 3],
) {
    let [x, y, z] = origin;
    let [ixx, iyy, izz] = inertia;
    let _ = write!(
        out,
        r#"  <link name="{name}">
    <visual>
      <origin xyz="{x:.4} {y:.4} {z:.4}" rpy="0 {rpy_y:.6} 0"/>
      <geometry>{visual}</geometry>
    </visual>
    <collision>
      <origin xyz="{x:.4} {y:.4} {z:.4}" rpy="0 {rpy_y:.6} 0"/>
      <geometry>{visual}</geometry>
    </collision>
    <inertial>
      <origin xyz="{x:.4} {y:.4} {z:.4}"/>
      <mass value="{mass:.4}"/>
      <inertia ixx="{ixx:.6}" ixy="0" ixz="0" iyy="{iyy:.6}" iyz="0" izz="{izz:.6}"/>
    </inertial>
  </link>
"#
    );
}

#[allow(clippy::too_many_arguments)]
fn joint(
    out: &mut String,
    name: &str,
    parent: &str,
    child: &str,
    xyz: [f64; 3],
    yaw: f64,
    axis: &str,
    limits: Option<([f64; 2], f64, f64)>,
) {
    let kind = if limits.is_some() {
        "revolute"
    } else {
        "fixed"
    };
    let [x, y, z] = xyz;
    let _ = write!(
        out,
        r#"  <joint name="{name}" type="{kind}">
    <parent link="{parent}"/>
    <child link="{child}"/>
    <origin xyz="{x:.4} {y:.4} {z:.4}" rpy="0 0 {yaw:.6}"/>
"#
    );
    if let Some(([lo, hi], effort, velocity)) = limits {
        let _ = write!(
            out,
            r#"    <axis xyz="{axis}"/>
    <limit lower="{lo:.4}" upper="{hi:.4}" effort="{effort:.1}" velocity="{velocity:.1}"/>
"#
        );
    }
    out.push_str("  </joint>\n");
}

/// The URDF text of the robot built as `spec`.
pub fn urdf(spec: &RobotSpec) -> String {
    let mut out = String::from(
        "<?xml version=\"1.0\"?>\n<!-- hexnav's physics hexapod; generated from hexnav_physics::robot::RobotSpec (do not edit by hand). -->\n<robot name=\"hexnav_hexapod\">\n",
    );
    let [bx, by, bz] = spec.body_size_m;
    let body = format!(r#"<box size="{bx:.4} {by:.4} {bz:.4}"/>"#);
    link(
        &mut out,
        "base_link",
        &body,
        [0.0; 3],
        0.0,
        spec.body_mass_kg,
        inertia_box(spec.body_mass_kg, spec.body_size_m),
    );
    for leg in 0..LEGS {
        leg_links(&mut out, spec, leg);
    }
    out.push_str("</robot>\n");
    out
}

/// Leg `leg`'s links and joints.
fn leg_links(out: &mut String, spec: &RobotSpec, leg: usize) {
    let half_pi = std::f64::consts::FRAC_PI_2;
    let ([mx, my], yaw) = spec.mount(leg);
    let name = LEG_NAMES[leg];
    let mut parent = "base_link".to_string();
    for (j, part) in JOINT_NAMES.iter().enumerate() {
        let child = format!("{name}_{part}_link");
        let (len, r, m) = (
            spec.link_lengths_m[j],
            spec.link_radii_m[j],
            spec.link_masses_kg[j],
        );
        let geometry = format!(r#"<cylinder radius="{r:.4}" length="{len:.4}"/>"#);
        let inertia = inertia_box(m, [len, 2.0 * r, 2.0 * r]);
        link(
            out,
            &child,
            &geometry,
            [len / 2.0, 0.0, 0.0],
            half_pi,
            m,
            inertia,
        );
        let (xyz, jyaw, axis) = match j {
            0 => ([mx, my, 0.0], yaw, "0 0 1"),
            _ => ([spec.link_lengths_m[j - 1], 0.0, 0.0], 0.0, "0 1 0"),
        };
        let limits = (
            spec.joint_limits_rad[j],
            spec.motor_max_torque_nm,
            spec.joint_max_speed_rad_s,
        );
        joint(
            out,
            &format!("{name}_{part}_joint"),
            &parent,
            &child,
            xyz,
            jyaw,
            axis,
            Some(limits),
        );
        parent = child;
    }
    let foot = format!("{name}_foot_link");
    let sphere = format!(r#"<sphere radius="{:.4}"/>"#, spec.foot_radius_m);
    let rf = spec.foot_radius_m;
    link(
        out,
        &foot,
        &sphere,
        [0.0; 3],
        0.0,
        spec.foot_mass_kg,
        inertia_box(spec.foot_mass_kg, [2.0 * rf; 3]),
    );
    let tibia = [spec.link_lengths_m[2], 0.0, 0.0];
    joint(
        out,
        &format!("{name}_foot_joint"),
        &parent,
        &foot,
        tibia,
        0.0,
        "",
        None,
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_urdf_names_every_joint_and_link_once() {
        let text = urdf(&RobotSpec::default());
        for leg in LEG_NAMES {
            for part in JOINT_NAMES {
                assert_eq!(
                    text.matches(&format!(
                        "<joint name=\"{leg}_{part}_joint\" type=\"revolute\">"
                    ))
                    .count(),
                    1
                );
                assert_eq!(
                    text.matches(&format!("<link name=\"{leg}_{part}_link\">"))
                        .count(),
                    1
                );
            }
            assert_eq!(
                text.matches(&format!("<link name=\"{leg}_foot_link\">"))
                    .count(),
                1
            );
        }
        assert_eq!(text.matches("<link ").count(), 1 + 6 * 4);
        assert_eq!(text.matches("<joint ").count(), 6 * 4);
    }
}
