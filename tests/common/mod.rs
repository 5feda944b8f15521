//! What the integration tests share: running the binary and showing what
//! it said when an assertion fails.
#![allow(dead_code)]

#[cfg(unix)]
pub mod cyclone;

use std::process::{Command, Output};

/// Runs `hexnav ARGS...` to completion.
pub fn hexnav(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hexnav"))
        .args(args)
        .output()
        .expect("run hexnav")
}

/// Exit status, stdout and stderr of a run, for assertion messages.
pub fn text(o: &Output) -> String {
    format!(
        "status {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// `planner.base_height_m:=H` for the physics world's robot (what
/// `hexnav sim --family` tells its own Navigator): a replay of its bags, or
/// a node driving it, must be told too.
pub fn physics_base_height() -> String {
    let mut nav = hexnav::nav::params::Params::default();
    let physical = hexnav::sim::physical::PhysicalParams::default();
    hexnav::sim::physical::describe_robot(&mut nav, &physical);
    format!("planner.base_height_m:={}", nav.planner.base_height_m)
}

/// Hands one demo-recording message to `nav` at `now`.
pub fn feed(
    nav: &mut hexnav::nav::navigator::Navigator,
    now: u64,
    msg: &hexnav::demo::DemoMessage,
) -> Vec<hexnav::nav::navigator::Output> {
    use hexnav::demo::DemoMessage;
    use hexnav::nav::navigator::Input;
    match msg {
        DemoMessage::Cloud(c) => nav.handle(now, Input::Cloud(c)),
        DemoMessage::Odometry(o) => nav.handle(now, Input::Odometry(o)),
        DemoMessage::Goal(g) => nav.handle(now, Input::Goal(g)),
        DemoMessage::TfStatic(t) => nav.handle(
            now,
            Input::Transforms {
                msg: t,
                is_static: true,
            },
        ),
    }
}
