//! The weights format round-trips exactly, is refused clearly when damaged, exports as
//! safetensors, and a trained policy loaded into a fresh agent acts the same.

use mdrl_core::{FRAME_LEN, FusionConfig, Rng};
use mdrl_learn::container::Container;
use mdrl_learn::trainer::Agent;
use mdrl_learn::weights::WEIGHTS;
use mdrl_learn::{
    Algorithm, DdpgAgent, DdpgConfig, DqnAgent, DqnConfig, Policy, PolicyOutputs, RunConfig,
    TrainingSettings, WeightsHeader, cpu_device,
};

fn header(algorithm: Algorithm, n: usize) -> WeightsHeader {
    WeightsHeader {
        format: 1,
        algorithm,
        stack_frames: n,
        trained_steps: 42,
        world: "simple".into(),
        seed: 3,
        preset: "test".into(),
        fusion: FusionConfig::default(),
        training: None,
    }
}

/// A DQN agent with fresh networks for n-frame states, seeded.
fn fresh_dqn(n: usize) -> Agent {
    Agent::Dqn(DqnAgent::new(
        DqnConfig::default(),
        n,
        &cpu_device(),
        &mut Rng::new(1),
    ))
}

fn state(n: usize) -> Vec<f32> {
    let mut rng = Rng::new(4);
    (0..n * FRAME_LEN).map(|_| rng.next_f32()).collect()
}

#[test]
fn dqn_weights_round_trip_exactly() {
    let device = cpu_device();
    let agent = fresh_dqn(5);
    let policy = Policy::from_agent(&agent, header(Algorithm::Dqn, 5), &device);
    let bytes = policy.to_bytes();
    assert!(bytes.len() < 8_000_000, "compact: {} bytes", bytes.len());
    let loaded = Policy::from_bytes(&bytes, &device).unwrap();
    assert_eq!(loaded.header, policy.header);
    assert_eq!(
        loaded.act(&state(5)).unwrap(),
        policy.act(&state(5)).unwrap()
    );
    let PolicyOutputs::Q(q) = loaded.act(&state(5)).unwrap().1 else {
        panic!("a DQN gives Q values")
    };
    assert!(q.iter().all(|v| v.is_finite()));
}

#[test]
fn ddpg_weights_carry_the_critic_and_load_into_an_agent() {
    let device = cpu_device();
    let agent = Agent::Ddpg(DdpgAgent::new(
        DdpgConfig::default(),
        1,
        &device,
        &mut Rng::new(2),
    ));
    let policy = Policy::from_agent(&agent, header(Algorithm::Ddpg, 1), &device);
    let loaded = Policy::from_bytes(&policy.to_bytes(), &device).unwrap();
    assert_eq!(
        loaded.act(&state(1)).unwrap(),
        policy.act(&state(1)).unwrap()
    );

    let mut fresh = Agent::Ddpg(DdpgAgent::new(
        DdpgConfig::default(),
        1,
        &device,
        &mut Rng::new(99),
    ));
    fresh.load_policy(&loaded).unwrap();
    let Agent::Ddpg(fresh) = fresh else {
        unreachable!()
    };
    let PolicyOutputs::Actor(expected) = policy.act(&state(1)).unwrap().1 else {
        panic!()
    };
    assert_eq!(
        fresh.policy(&state(1)),
        expected,
        "the agent now acts as the loaded policy"
    );

    let mut dqn = fresh_dqn(1);
    assert_eq!(dqn.load_policy(&loaded).unwrap_err().field, "algorithm");
}

#[test]
fn the_fusion_a_policy_was_trained_with_travels_with_its_weights_into_acting() {
    let device = cpu_device();
    let agent = fresh_dqn(4);
    let mut trained_with = header(Algorithm::Dqn, 4);
    trained_with.fusion.bumpers = true;
    let loaded = Policy::from_bytes(
        &Policy::from_agent(&agent, trained_with, &device).to_bytes(),
        &device,
    )
    .unwrap();
    assert!(loaded.header.fusion.bumpers);
    let config = loaded.run_config();
    assert!(config.fusion.bumpers, "acting fuses as training did");
    assert_eq!(config.memory.stack_frames, 4);
    assert_eq!(config.algorithm, Algorithm::Dqn);
    config.validate().unwrap();

    // A header from before the field existed: the paper's fusion.
    let legacy = r#"{"format": 1, "algorithm": "dqn", "stack_frames": 8, "trained_steps": 1,
        "world": "simple", "seed": 1, "preset": "dqn-n8"}"#;
    let legacy: WeightsHeader = serde_json::from_str(legacy).unwrap();
    assert_eq!(legacy.fusion, FusionConfig::default());
}

/// Writes a fresh agent of `trained`'s network (with a head or layer the paper's network lacks) with its
/// training settings, reads it back and checks it acts as before, and that the same
/// parameters under a header naming the paper's network are refused; returns the loaded file.
fn round_trips_as_the_network_it_names(trained: &RunConfig, seed: u64) -> Policy {
    let device = cpu_device();
    trained.validate().unwrap();
    let n = trained.memory.stack_frames;
    let agent = Agent::Dqn(DqnAgent::new(
        trained.dqn.clone(),
        n,
        &device,
        &mut Rng::new(seed),
    ));
    let with_settings = WeightsHeader {
        training: Some(TrainingSettings::of(trained)),
        ..header(Algorithm::Dqn, n)
    };
    let policy = Policy::from_agent(&agent, with_settings, &device);
    let loaded = Policy::from_bytes(&policy.to_bytes(), &device).unwrap();
    assert_eq!(
        loaded.act(&state(n)).unwrap(),
        policy.act(&state(n)).unwrap()
    );
    let mismatched = Policy::from_agent(&agent, header(Algorithm::Dqn, n), &device).to_bytes();
    let error = Policy::from_bytes(&mismatched, &device).unwrap_err();
    assert!(error.0.contains("does not fit"), "{error}");
    loaded
}

/// A dueling network's file says so in its training header, and loads into the network it names.
#[test]
fn a_dueling_network_round_trips_and_its_file_says_it_is_one() {
    let mut trained = RunConfig::preset("dqn-n1").unwrap();
    trained.dqn.dueling = true;
    assert!(
        round_trips_as_the_network_it_names(&trained, 1)
            .run_config()
            .dqn
            .dueling
    );
}

/// A network with the band-prediction head (`dqn.band_prediction_weight`) loads back with it,
/// so learning on keeps training the head, and acts as it did.
#[test]
fn a_network_with_the_band_head_round_trips() {
    let mut trained = RunConfig::preset("explore-dqn-novelty-led-n1").unwrap();
    trained.dqn.band_prediction_weight = 1.0;
    let loaded = round_trips_as_the_network_it_names(&trained, 2);
    assert_eq!(loaded.run_config().dqn.band_prediction_weight, 1.0);
}

/// A recurrent network (`dqn.recurrent`) loads back as one: its one-channel trunk and its GRU
/// fit no paper's network of the same n.
#[test]
fn a_recurrent_network_round_trips() {
    let mut trained = RunConfig::preset("explore-dqn-novelty-led-n5").unwrap();
    trained.dqn.recurrent = true;
    let loaded = round_trips_as_the_network_it_names(&trained, 3);
    assert!(loaded.run_config().dqn.recurrent);
}

/// A run's reward, action scales and agent settings travel with its weights, so acting and
/// learning on (`mdrl eval --learn`) repeat them; a file from before the field existed learns
/// on with the preset's.
#[test]
fn the_training_settings_travel_with_the_weights_into_learning_on() {
    let device = cpu_device();
    let mut trained = RunConfig::preset("dqn-n8").unwrap();
    trained.reward.collision_penalty = 3.0;
    trained.actions.forward_speed_mps = 0.2;
    trained.dqn.gamma = 0.9;
    trained.dqn.double = true;
    trained.memory.replay_capacity = 30_000;
    trained.train_every = 2;
    let with_settings = WeightsHeader {
        training: Some(TrainingSettings::of(&trained)),
        ..header(Algorithm::Dqn, 8)
    };
    let bytes = Policy::from_agent(&fresh_dqn(8), with_settings, &device).to_bytes();
    let config = Policy::from_bytes(&bytes, &device).unwrap().run_config();
    assert_eq!(config.reward, trained.reward);
    assert_eq!(config.actions, trained.actions);
    assert_eq!(config.dqn, trained.dqn);
    assert_eq!(config.memory.replay_capacity, 30_000);
    assert_eq!(config.train_every, 2);
    config.validate().unwrap();

    let legacy = Policy::from_agent(&fresh_dqn(8), header(Algorithm::Dqn, 8), &device);
    let preset = RunConfig::preset("dqn-n8").unwrap();
    let config = legacy.run_config();
    assert_eq!((config.reward, config.dqn), (preset.reward, preset.dqn));
}

#[test]
fn damaged_or_stale_weights_are_refused_with_a_reason() {
    let device = cpu_device();
    let agent = fresh_dqn(2);
    let bytes = Policy::from_agent(&agent, header(Algorithm::Dqn, 2), &device).to_bytes();
    let cut = Policy::from_bytes(&bytes[..bytes.len() / 2], &device)
        .unwrap_err()
        .0;
    assert!(cut.contains("damaged") && cut.contains("CRC-32"), "{cut}");
    assert!(Policy::from_bytes(b"not weights at all", &device).is_err());
    // A state of another length is an error, not a panic in the network.
    let policy = Policy::from_bytes(&bytes, &device).unwrap();
    let error = policy.act(&[0.5; 100]).unwrap_err().0;
    assert!(error.contains("100 floats"), "{error}");
    // A header that claims another network shape than the tensors have, in a file whose
    // checksum is right: a stale file.
    let mut container = Container::from_bytes(&bytes, &WEIGHTS).unwrap();
    let header = String::from_utf8(container.get("header").unwrap().to_vec()).unwrap();
    let changed = header.replace("\"stack_frames\": 2", "\"stack_frames\": 3");
    assert_ne!(changed, header);
    container.put("header", changed.into_bytes());
    let stale = Policy::from_bytes(&container.to_bytes(&WEIGHTS), &device);
    assert!(stale.is_err(), "n = 3 does not fit tensors made for n = 2");
    // A file from before checksums still loads.
    let plain = Container::from_bytes(&bytes, &WEIGHTS).unwrap();
    let old = Policy::from_bytes(&plain.to_unchecked_bytes(&WEIGHTS), &device).unwrap();
    assert_eq!(old.to_bytes(), bytes);
}

#[test]
fn safetensors_export_names_every_layer() {
    let device = cpu_device();
    let agent = fresh_dqn(8);
    let bytes = Policy::from_agent(&agent, header(Algorithm::Dqn, 8), &device)
        .to_safetensors()
        .unwrap();
    let header_len = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let header: serde_json::Value = serde_json::from_slice(&bytes[8..8 + header_len]).unwrap();
    for name in [
        "trunk.conv1.weight",
        "trunk.conv3.bias",
        "fc1.weight",
        "out.bias",
    ] {
        assert!(header.get(name).is_some(), "{name} missing from {header}");
    }
    assert_eq!(
        header["trunk.conv1.weight"]["shape"],
        serde_json::json!([32, 8, 8, 8])
    );
}
