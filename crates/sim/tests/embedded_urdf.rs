//! The URDFs the crate carries (`urdf/`, inside the crate so that its package holds them) are
//! the robot files the runtime, the robot TOMLs and MuJoCo load (`robots/`), byte for byte: a
//! change to one without the other fails here.

use std::path::Path;

fn robot_file(name: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../robots")
        .join(name);
    std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (the workspace's robots/ folder)", path.display()))
}

#[test]
fn the_embedded_urdfs_are_the_robot_files() {
    for (name, embedded) in [
        ("bbot.urdf", include_str!("../urdf/bbot.urdf")),
        ("doggo.urdf", include_str!("../urdf/doggo.urdf")),
    ] {
        assert!(
            robot_file(name) == embedded,
            "crates/sim/urdf/{name} differs from robots/{name}: copy the robot file over"
        );
    }
}
