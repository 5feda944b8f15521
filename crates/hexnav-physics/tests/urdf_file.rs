//! The repository's URDF is the default robot's, as `urdf()` writes it
//! (`HEXNAV_BLESS_URDF=1` writes it again after a change to the build).

use hexnav_physics::robot::RobotSpec;
use hexnav_physics::urdf::urdf;

#[test]
fn the_repository_urdf_is_the_default_robot() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../ros/hexnav_description/urdf/hexapod.urdf"
    );
    let want = urdf(&RobotSpec::default());
    if std::env::var_os("HEXNAV_BLESS_URDF").is_some() {
        std::fs::write(path, &want).unwrap();
    }
    let have = std::fs::read_to_string(path).expect("ros/hexnav_description/urdf/hexapod.urdf");
    assert!(
        have == want,
        "hexapod.urdf is stale: run this test with HEXNAV_BLESS_URDF=1"
    );
}
