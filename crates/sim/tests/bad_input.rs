//! Malformed descriptions and configurations give typed errors naming the file and element.

use std::path::PathBuf;

use upright_sim::effects::{Effect, Saturation};
use upright_sim::{InputEffects, RobotDescription, RobotSim, SimError};

mod support;

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

#[test]
fn missing_file_is_an_io_error_naming_it() {
    let err = RobotDescription::load(data("does_not_exist.urdf")).unwrap_err();
    assert!(matches!(&err, SimError::Io { file, .. } if file.ends_with("does_not_exist.urdf")));
}

#[test]
fn malformed_xml_is_reported_with_the_file() {
    let err = RobotDescription::load(data("malformed.urdf")).unwrap_err();
    assert!(
        matches!(&err, SimError::MalformedUrdf { file, .. } if file.ends_with("malformed.urdf")),
        "{err}"
    );
}

#[test]
fn negative_mass_names_the_link() {
    let err = RobotDescription::load(data("negative_mass.urdf")).unwrap_err();
    assert!(
        matches!(&err, SimError::NegativeMass { link, mass, .. } if link == "base" && *mass == -1.0),
        "{err}"
    );
}

#[test]
fn missing_mesh_names_the_link_and_path() {
    let err = RobotDescription::load(data("missing_mesh.urdf")).unwrap_err();
    assert!(
        matches!(&err, SimError::MissingMesh { link, mesh, .. } if link == "base" && mesh.ends_with("meshes/nowhere.stl")),
        "{err}"
    );
}

#[test]
fn a_joint_to_an_unknown_link_is_an_error_not_a_panic() {
    let err = RobotDescription::load(data("unknown_link.urdf")).unwrap_err();
    assert!(
        matches!(&err, SimError::UnknownLink { joint, link, .. } if joint == "j" && link == "ghost"),
        "{err}"
    );
}

#[test]
fn asking_for_an_unknown_joint_is_a_typed_error() {
    let d = RobotDescription::load(data("pendulum.urdf")).expect("valid file");
    let err = d.joint_limits("elbow").unwrap_err();
    assert!(
        matches!(&err, SimError::UnknownJoint { joint, .. } if joint == "elbow"),
        "{err}"
    );
}

#[test]
fn a_robot_file_without_the_joints_the_model_drives_is_rejected() {
    // Bbot's robot file pointed at a pendulum's URDF.
    let mut config = support::robot("bbot.toml");
    config.urdf = Some(data("pendulum.urdf").display().to_string());
    let err = RobotSim::new(&config)
        .err()
        .expect("pendulum is not a Bbot");
    assert!(
        matches!(
            &err,
            SimError::MissingLink { .. }
                | SimError::UnknownJoint { .. }
                | SimError::RobotFile { .. }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("pendulum.urdf"), "{err}");
}

#[test]
fn invalid_effect_parameters_are_rejected() {
    let config = support::robot("bbot.toml");
    let inputs = InputEffects {
        saturation: Some(Effect::declared(Saturation { limit: f64::NAN })),
        ..InputEffects::default()
    };
    let err = RobotSim::with_input_effects(&config, &inputs)
        .err()
        .expect("NaN limit");
    assert!(matches!(
        err,
        SimError::InvalidConfig {
            field: "saturation.limit",
            ..
        }
    ));
}

#[test]
fn invalid_rates_are_rejected() {
    let mut config = support::robot("bbot.toml");
    config.set_rate_hz(-80.0);
    assert!(matches!(
        RobotSim::new(&config).err(),
        Some(SimError::InvalidConfig {
            field: "control_hz",
            ..
        })
    ));
}
