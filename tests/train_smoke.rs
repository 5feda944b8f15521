//! Supervised training of the capability module learns: the loss falls and
//! held-out transitions are predicted, in a second-long run.

use hexnav::core::actions::Mechanism;
use hexnav::core::capability::CapabilityModel;
use hexnav::train::supervised::{train, SupervisedOptions, TrainEnv};

#[test]
fn a_short_maze_training_run_learns_the_dynamics() {
    let mut options = SupervisedOptions::for_env(TrainEnv::Maze(Mechanism::News));
    options.steps = 250;
    options.batch = 512;
    options.maps = 60;
    options.heldout_maps = 20;
    options.seed = 11;
    let mut losses = Vec::new();
    let (model, report) = train(&options, |p| losses.push(p.loss)).unwrap();
    assert!(losses.len() >= 3);
    assert!(
        losses.last().unwrap() * 10.0 < losses[0],
        "loss falls by 10x: {losses:?}"
    );
    assert!(report.heldout_accuracy > 0.99, "{report:?}");
    // The weights carry what they were trained for and load back.
    let back = CapabilityModel::from_safetensors(&model.to_safetensors().unwrap()).unwrap();
    assert_eq!(back.meta.environment, "maze");
    assert_eq!(back.meta.mechanism, "news");
    assert!(back
        .meta
        .training
        .iter()
        .any(|(k, _)| k == "heldout_accuracy"));
}

#[test]
fn bad_options_are_an_error() {
    let mut options = SupervisedOptions::for_env(TrainEnv::Terrain);
    options.steps = 0;
    assert!(train(&options, |_| {}).is_err());
}
