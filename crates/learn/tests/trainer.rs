//! The trainer over the simulator: smoke runs of both agents in every shipped world, a
//! checkpoint that continues a run exactly, and steps from a policy run apart from the trainer
//! (the browser's WebGPU path) that are the trainer's own steps.

use mdrl_core::Body;
use mdrl_learn::{Algorithm, RunConfig, Trainer, cpu_device};
use mdrl_sim::{SimBody, SimConfig, shipped};

fn small(preset: &str, world: &str) -> RunConfig {
    let mut config = RunConfig::preset(preset).unwrap();
    config.world = world.to_string();
    config.steps = 120;
    config.learning_starts = 40;
    config.metrics_window = 40;
    config.memory.replay_capacity = 500;
    config.dqn.batch_size = 4;
    config.ddpg.batch_size = 4;
    config
}

fn body(world: &str, seed: u64) -> SimBody {
    SimBody::new(
        shipped::world(world).unwrap().unwrap(),
        SimConfig::default(),
        seed,
    )
    .unwrap()
}

#[test]
fn both_agents_train_a_few_steps_in_every_world() {
    let device = cpu_device();
    for world in shipped::names() {
        for preset in ["dqn-n5", "ddpg"] {
            let config = small(preset, world);
            let mut trainer = Trainer::new(config.clone(), body(world, 3), &device).unwrap();
            let mut records = Vec::new();
            let mut losses = 0;
            while !trainer.is_finished() {
                let report = trainer.step(0.0).unwrap();
                losses += usize::from(report.td_loss.is_some());
                if let Some(loss) = report.td_loss {
                    assert!(loss.is_finite(), "{preset} in {world}: loss {loss}");
                }
                assert_eq!(
                    report.actor_loss.is_some(),
                    config.algorithm == Algorithm::Ddpg && report.td_loss.is_some()
                );
                records.extend(report.record);
            }
            assert_eq!(trainer.steps(), 120);
            assert_eq!(
                losses,
                120 - 39,
                "{preset}: one update per step from step 40"
            );
            let steps: Vec<u64> = records.iter().map(|r| r.step).collect();
            assert_eq!(steps, vec![40, 80, 120]);
            assert!(
                records
                    .iter()
                    .all(|r| r.coverage > 0.0 && r.reward_window.is_finite())
            );
            assert_eq!(trainer.replay().len(), 120);
        }
    }
}

#[test]
fn a_resumed_run_continues_exactly_like_an_uninterrupted_one() {
    resumes_exactly(small("dqn-n8", "simple"));
}

#[test]
fn a_resumed_run_with_the_novelty_bonus_reversal_penalty_and_held_turns_continues_exactly() {
    // Their memories (the cells visited, the last action, the turn being held) are in the
    // checkpoint: without them the resumed run's rewards and actions, and so its replay, would
    // differ.
    let mut config = small("explore-dqn-n8", "simple");
    config.reward.reversal_penalty = 2.0;
    config.actions.turn_hold_steps = 3;
    config.dqn.epsilon_anneal_steps = 100;
    // Random enough that the checkpoint at step 150 falls inside a held turn.
    config.dqn.epsilon_end = 0.5;
    resumes_exactly(config);
}

#[test]
fn a_resumed_run_with_committed_turns_continues_exactly() {
    // The last turn and its window are in the checkpoint: without them the resumed run could
    // reverse a turn the uninterrupted one may not.
    let mut config = small("explore-dqn-n8", "simple");
    // The paper's action choice, and only the option under test.
    config.actions = mdrl_core::ActionConfig::default();
    config.actions.turn_commit_steps = 6;
    config.dqn.epsilon_anneal_steps = 100;
    config.dqn.epsilon_end = 0.5;
    resumes_exactly(config);
}

#[test]
fn a_resumed_ddpg_run_with_committed_turns_continues_exactly() {
    let mut config = small("explore-ddpg-visits", "simple");
    config.actions.turn_commit_steps = 6;
    config.ddpg.noise_sigma = 1.0;
    resumes_exactly(config);
}

/// The 301 states of a 300-step drive of random actions in `simple` (seed 6, nothing learnt)
/// by `explore-dqn-visits-n1` as `change` leaves it: two drives with the same changes take the
/// same actions, so their states can be compared pixel by pixel.
fn random_drive_states(change: impl FnOnce(&mut RunConfig)) -> Vec<Vec<f32>> {
    let mut config = small("explore-dqn-visits-n1", "simple");
    config.steps = 300;
    change(&mut config);
    let mut trainer = Trainer::new(config, body("simple", 6), &cpu_device()).unwrap();
    trainer.set_learning(false);
    trainer.set_exploration(Some(1.0));
    let mut states = vec![trainer.observe().to_vec()];
    while !trainer.is_finished() {
        trainer.step(0.0).unwrap();
        states.push(trainer.observe().to_vec());
    }
    states
}

#[test]
fn a_resumed_run_with_the_visit_band_continues_exactly() {
    // The band is drawn from the cells visited, which the checkpoint must carry even with the
    // novelty bonus off.
    let mut config = small("explore-dqn-visits-n8", "simple");
    config.reward.novelty_bonus = 0.0;
    resumes_exactly(config);
}

#[test]
fn the_visit_band_replaces_the_top_rows_of_each_frame_and_nothing_else() {
    // Two drives of the same random actions, with and without the band: below the band their
    // states agree, and the band's rows, one value per column repeated down them, change as
    // the body leaves floor behind.
    let drive = |rows: usize| random_drive_states(|config| config.fusion.visit_rows = rows);
    let (banded, plain) = (drive(8), drive(0));
    let band_len = 8 * mdrl_core::FRAME_WIDTH;
    let mut differs = 0;
    let mut bands = std::collections::HashSet::new();
    for (b, p) in banded.iter().zip(&plain) {
        assert_eq!(b[band_len..], p[band_len..]);
        let band = &b[..band_len];
        for row in band.chunks_exact(mdrl_core::FRAME_WIDTH) {
            assert_eq!(row, &band[..mdrl_core::FRAME_WIDTH]);
        }
        // A share of four samples, in bytes.
        assert!(
            band.iter()
                .all(|v| [0, 63, 127, 191, 255].contains(&((v * 255.0).round() as u8))),
            "{band:?}"
        );
        differs += usize::from(band != &p[..band_len]);
        bands.insert(
            band.iter()
                .map(|v| (v * 255.0).round() as u8)
                .collect::<Vec<_>>(),
        );
    }
    assert!(
        differs > 150,
        "the band is drawn: {differs} of 301 states differ"
    );
    assert!(
        bands.len() > 50,
        "it follows the drive: {} bands",
        bands.len()
    );
    // Visited floor shows: some column reads less than all-new while the camera sees the way
    // open past the farthest sample (a wall nearer than that lowers a column too).
    let level = (mdrl_core::FRAME_HEIGHT / 2 - 1) * mdrl_core::FRAME_WIDTH;
    let seen_stale = banded.iter().any(|state| {
        (0..mdrl_core::FRAME_WIDTH).any(|u| state[u] < 0.99 && state[level + u] * 5.0 > 2.5)
    });
    assert!(
        seen_stale,
        "floor driven over shows somewhere with the way open"
    );
}

/// The band rows `top..bottom` (flat offsets) of each state of a drive `with` a band, after
/// checking that the rows above and below are those of the same drive `without` it and that the
/// band's rows all repeat its first row: that first row of each state.
fn band_rows<'a>(
    with: &'a [Vec<f32>],
    without: &[Vec<f32>],
    top: usize,
    bottom: usize,
) -> Vec<&'a [f32]> {
    let width = mdrl_core::FRAME_WIDTH;
    with.iter()
        .zip(without)
        .map(|(w, p)| {
            assert_eq!(w[..top], p[..top], "the bands above are the same");
            assert_eq!(w[bottom..], p[bottom..], "the depth below is the same");
            let band = &w[top..bottom];
            for row in band.chunks_exact(width) {
                assert_eq!(row, &band[..width]);
            }
            &band[..width]
        })
        .collect()
}

#[test]
fn a_resumed_run_with_the_frontier_band_continues_exactly() {
    // The band is drawn from the floor seen and the cells visited: the checkpoint must carry
    // both, or the resumed run's frames (in its replay) differ from the straight run's.
    let mut config = small("explore-dqn-visits-n1", "simple");
    config.fusion.frontier_rows = 4;
    resumes_exactly(config);
}

#[test]
fn the_frontier_band_takes_the_rows_below_the_visit_band_and_shows_floor_out_of_view() {
    // Two drives of the same random actions, with and without the frontier band: the visit
    // band above it and the depth below it agree, its rows repeat one value per column, and
    // after the body has turned, it shows seen floor in directions the camera is not facing.
    let drive = |rows: usize| random_drive_states(|config| config.fusion.frontier_rows = rows);
    let (with, without) = (drive(4), drive(0));
    let width = mdrl_core::FRAME_WIDTH;
    let mut drawn = 0;
    let mut out_of_view = 0;
    for band in band_rows(&with, &without, 8 * width, 12 * width) {
        drawn += usize::from(band.iter().any(|&v| v > 0.0));
        // The camera sees ±29°: columns 0 to 30 and 49 to 79 look more than 45° off the
        // heading.
        out_of_view += usize::from(
            band.iter()
                .enumerate()
                .any(|(u, &v)| (u <= 30 || u >= 49) && v > 0.0),
        );
    }
    assert!(drawn > 150, "the band is drawn: {drawn} of 301 states");
    assert!(
        out_of_view > 50,
        "it shows seen floor beside and behind the body: {out_of_view} of 301 states"
    );
}

#[test]
fn a_resumed_run_with_the_planner_band_continues_exactly() {
    // The band is drawn from the planner's memory of seen and covered floor and its target:
    // the checkpoint must carry them, or the resumed run's frames differ from the straight
    // run's.
    let mut config = small("explore-dqn-novelty-led-n1", "simple");
    config.fusion.planner_rows = 4;
    resumes_exactly(config);
}

#[test]
fn the_planner_band_takes_the_rows_below_the_visit_band_and_points_beyond_the_view() {
    // Two drives of the same random actions, with and without the planner band: the visit
    // band above it and the depth below it agree, its rows repeat one row, lit around a single
    // column when there is a waypoint, and the waypoint is at times beside or behind the body,
    // where the camera cannot see.
    let drive = |rows: usize| random_drive_states(|config| config.fusion.planner_rows = rows);
    let (with, without) = (drive(4), drive(0));
    let width = mdrl_core::FRAME_WIDTH;
    let mut lit = 0;
    let mut out_of_view = 0;
    let mut columns = std::collections::BTreeSet::new();
    for band in band_rows(&with, &without, 8 * width, 12 * width) {
        let brightest = band.iter().filter(|&&v| v == 1.0).count();
        let shown = band.iter().filter(|&&v| v > 0.0).count();
        if brightest == 0 {
            assert_eq!(shown, 0, "nothing lit without a waypoint: {band:?}");
            continue;
        }
        assert_eq!((brightest, shown), (1, 7), "{band:?}");
        let column = band.iter().position(|&v| v == 1.0).unwrap();
        lit += 1;
        columns.insert(column);
        // The camera sees ±29°: columns 0 to 30 and 49 to 79 look more than 45° off the
        // heading.
        out_of_view += usize::from(!(31..49).contains(&column));
    }
    assert!(lit > 250, "a waypoint is shown: {lit} of 301 states");
    assert!(columns.len() > 10, "it follows the drive: {columns:?}");
    assert!(
        out_of_view > 20,
        "it points beside and behind the body: {out_of_view} of {lit} states"
    );
}

#[test]
fn re_targeting_turns_the_planner_band_with_a_body_that_steers_itself() {
    // Two drives of the same random actions with the planner band, with and without
    // re-targeting. Random turns leave a kept target behind the body; re-targeting gives way
    // to one ahead, so its band points behind the body (more than 90° off the heading) on
    // fewer states.
    let without = random_drive_states(|_| {});
    let behind = |retarget: bool| {
        let with = random_drive_states(|config| {
            config.fusion.planner_rows = 4;
            config.fusion.planner_retarget = retarget;
        });
        let width = mdrl_core::FRAME_WIDTH;
        band_rows(&with, &without, 8 * width, 12 * width)
            .into_iter()
            .filter_map(|band| band.iter().position(|&v| v == 1.0))
            // Column 39.5 is straight ahead and 80 columns go round the body: 20 are 90°.
            .filter(|&column| (column as f32 - 39.5).abs() > 20.0)
            .count()
    };
    let (kept, retargeted) = (behind(false), behind(true));
    assert!(
        2 * retargeted < kept,
        "behind the body on {retargeted} states re-targeting, {kept} without"
    );
}

#[test]
fn a_resumed_run_with_frontier_progress_continues_exactly() {
    // The progress is measured on the floor seen and the cells visited, with no band drawn:
    // the checkpoint must carry both for the resumed run's rewards to be the straight run's.
    let mut config = small("explore-dqn-visits-n1", "simple");
    config.reward.frontier_progress = 10.0;
    resumes_exactly(config);
}

#[test]
fn a_resumed_run_with_mirror_augmentation_continues_exactly() {
    let mut config = small("explore-dqn-novelty-led-n1", "simple");
    config.dqn.mirror = true;
    resumes_exactly(config);
}

/// The band head's weights and optimiser state travel in the checkpoint, and its loss is in
/// every record once learning has started (and in none without the head).
#[test]
fn a_resumed_run_with_the_band_head_continues_exactly_and_records_its_loss() {
    let mut config = small("explore-dqn-novelty-led-n1", "simple");
    config.dqn.band_prediction_weight = 1.0;
    let records = resumes_exactly(config.clone());
    // Learning starts at step 50, the first record's last step.
    assert_eq!(records.len(), 6);
    assert!(
        records
            .iter()
            .all(|r| r.band_loss.is_some_and(|l| l.is_finite() && l > 0.0)),
        "{records:?}"
    );
    config.dqn.band_prediction_weight = 0.0;
    assert!(
        resumes_exactly(config)
            .iter()
            .all(|r| r.band_loss.is_none())
    );
}

/// A recurrent network's GRU and its optimiser state travel in the checkpoint too.
#[test]
fn a_resumed_run_with_a_recurrent_network_continues_exactly() {
    let mut config = small("explore-dqn-novelty-led-n5", "simple");
    config.dqn.recurrent = true;
    resumes_exactly(config);
}

/// Prioritised replay's priorities travel in the checkpoint: without them the resumed run
/// would draw other transitions than the straight run from step 150 on.
#[test]
fn a_resumed_run_with_prioritised_replay_continues_exactly() {
    let mut config = small("explore-dqn-novelty-led-n1", "simple");
    config.dqn.priority_alpha = 0.6;
    resumes_exactly(config);
}

/// Prioritised replay changes which transitions are learnt from, and its priorities follow
/// the TD errors: after a run every stored move has one above 0, and they differ.
#[test]
fn prioritised_replay_changes_what_is_learnt_and_keeps_a_priority_per_move() {
    let device = cpu_device();
    let run = |alpha: f32| {
        let mut config = small("explore-dqn-novelty-led-n1", "simple");
        config.dqn.priority_alpha = alpha;
        (config.steps, config.learning_starts, config.train_every) = (90, 50, 1);
        let mut trainer = Trainer::new(config, body("simple", 5), &device).unwrap();
        let mut losses = Vec::new();
        while !trainer.is_finished() {
            losses.extend(trainer.step(0.0).unwrap().td_loss);
        }
        let priorities: Vec<f64> = trainer
            .priorities()
            .map(|p| {
                (0..trainer.replay().transitions())
                    .map(|k| p.priority(k))
                    .collect()
            })
            .unwrap_or_default();
        (losses, priorities)
    };
    let (uniform, none) = run(0.0);
    let (prioritised, priorities) = run(0.6);
    assert!(none.is_empty(), "a uniform run keeps no priorities");
    assert_eq!(uniform.len(), prioritised.len());
    assert_ne!(uniform, prioritised, "the draws, and so the losses, differ");
    assert_eq!(priorities.len(), 90);
    assert!(priorities.iter().all(|&p| p > 0.0), "{priorities:?}");
    let distinct: std::collections::BTreeSet<u64> =
        priorities.iter().map(|p| p.to_bits()).collect();
    assert!(
        distinct.len() > 20,
        "updates set priorities from the TD errors: {distinct:?}"
    );
}

#[test]
fn mirror_augmentation_changes_what_is_learnt_and_nothing_before_learning_starts() {
    let device = cpu_device();
    let run = |mirror: bool| {
        let mut config = small("explore-dqn-novelty-led-n1", "simple");
        config.dqn.mirror = mirror;
        (config.steps, config.learning_starts, config.train_every) = (60, 50, 1);
        let mut trainer = Trainer::new(config, body("simple", 5), &device).unwrap();
        let mut poses = Vec::new();
        while !trainer.is_finished() {
            trainer.step(0.0).unwrap();
            poses.push(trainer.body().pose());
        }
        let header = mdrl_learn::WeightsHeader {
            stack_frames: 1,
            ..header()
        };
        let policy = mdrl_learn::Policy::from_agent(trainer.agent(), header, &device);
        let state: Vec<f32> = (0..4800).map(|i| (i % 80) as f32 / 80.0).collect();
        (poses, policy.act(&state).unwrap().1)
    };
    let (plain_poses, plain_q) = run(false);
    let (mirror_poses, mirror_q) = run(true);
    assert_eq!(
        plain_poses[..50],
        mirror_poses[..50],
        "the same drive until it learns"
    );
    assert_ne!(
        plain_q, mirror_q,
        "ten updates on mirrored halves learn something else"
    );
}

#[test]
fn frontier_progress_changes_only_the_reward_and_by_at_most_its_rate_times_the_distance_driven() {
    // Two drives of the same random actions, with and without the progress term (k = 10 per
    // metre): the states are the same pixel for pixel, and the rewards differ by at most
    // k times the distance each step drove: both ends of a step are measured on one memory, on
    // which the distance to the nearest novel seen cell moves no faster than the body.
    let k = 10.0;
    let drive = |progress: f32| {
        let mut config = small("explore-dqn-visits-n1", "simple");
        config.steps = 300;
        config.reward.frontier_progress = progress;
        // One choice a step, so that a third of the random steps drive.
        config.actions.turn_hold_steps = 1;
        config.actions.turn_commit_steps = 1;
        let mut trainer = Trainer::new(config, body("simple", 6), &cpu_device()).unwrap();
        trainer.set_learning(false);
        trainer.set_exploration(Some(1.0));
        let mut steps = vec![];
        let mut pose = [0.0f32, 0.0];
        while !trainer.is_finished() {
            let report = trainer.step(0.0).unwrap();
            let moved =
                ((report.pose.x - pose[0]).powi(2) + (report.pose.y - pose[1]).powi(2)).sqrt();
            pose = [report.pose.x, report.pose.y];
            steps.push((trainer.observe().to_vec(), report.reward, moved));
        }
        steps
    };
    let (with, without) = (drive(k), drive(0.0));
    let (mut paid, mut moves) = (0, 0);
    for (step, ((state, reward, moved), (plain_state, plain_reward, _))) in
        with.iter().zip(&without).enumerate().skip(1)
    {
        assert_eq!(
            state, plain_state,
            "step {step}: the frames are not touched"
        );
        let difference = reward - plain_reward;
        assert!(
            difference.abs() <= k * moved + 1e-4,
            "step {step}: {difference} for a move of {moved} m"
        );
        moves += usize::from(*moved > 0.01);
        paid += usize::from(difference.abs() > 1e-3);
    }
    assert!(moves > 50, "the drive moves: {moves} steps");
    assert!(
        paid > moves / 2,
        "most moves are paid or charged: {paid} of {moves}"
    );
}

#[test]
fn a_resumed_run_following_the_planner_continues_exactly() {
    // The heading reward reads the waypoint the state showed: the checkpoint must carry it
    // with the planner's memory, or the resumed run's rewards differ from the straight run's.
    let mut config = small("explore-dqn-novelty-led-n1", "simple");
    config.fusion.planner_rows = 4;
    config.reward.planner_heading = 20.0;
    // Re-targeting is the run's setting, which a resumed planner must be given again.
    config.fusion.planner_retarget = true;
    resumes_exactly(config);
}

/// A trainer for a 300-step drive of uniformly random actions, every step chosen, in `simple`
/// with the planner band, not learning, with `change` made to its config.
fn random_planner_drive(change: impl FnOnce(&mut RunConfig)) -> Trainer<SimBody> {
    let mut config = small("explore-dqn-novelty-led-n1", "simple");
    config.steps = 300;
    config.fusion.planner_rows = 4;
    config.actions.turn_hold_steps = 1;
    config.actions.turn_commit_steps = 1;
    change(&mut config);
    let mut trainer = Trainer::new(config, body("simple", 6), &cpu_device()).unwrap();
    trainer.set_learning(false);
    trainer.set_exploration(Some(1.0));
    trainer
}

#[test]
fn the_planner_turn_changes_only_the_reward_and_by_at_most_its_rate_times_the_turn() {
    // The same random drive with the planner band, with and without the turn reward (k = 10
    // per radian), no heading reward: the states are the same pixel for pixel, and the rewards
    // differ by at most k times each step's turn, by nothing on a step that did not turn, and
    // on some turns by a payment, on others by a charge.
    let k = 10.0;
    let drive = |turn: f32| {
        let mut trainer = random_planner_drive(|config| config.reward.planner_turn = turn);
        let mut steps = vec![];
        let mut yaw = trainer.body().pose().yaw;
        while !trainer.is_finished() {
            let report = trainer.step(0.0).unwrap();
            let turned = mdrl_core::normalize_angle(report.pose.yaw - yaw);
            yaw = report.pose.yaw;
            steps.push((trainer.observe().to_vec(), report.reward, turned));
        }
        steps
    };
    let (with, without) = (drive(k), drive(0.0));
    let (mut paid, mut charged) = (0, 0);
    for (step, ((state, reward, turned), (plain_state, plain_reward, _))) in
        with.iter().zip(&without).enumerate()
    {
        assert_eq!(
            state, plain_state,
            "step {step}: the frames are not touched"
        );
        let difference = reward - plain_reward;
        assert!(
            difference.abs() <= k * turned.abs() + 1e-4,
            "step {step}: {difference} for a turn of {turned} rad"
        );
        if *turned == 0.0 {
            assert_eq!(difference, 0.0, "step {step}: no turn, no payment");
        }
        paid += usize::from(difference > 0.5);
        charged += usize::from(difference < -0.5);
    }
    assert!(paid > 10 && charged > 10, "paid {paid}, charged {charged}");
}

#[test]
fn the_planner_heading_changes_only_the_reward_and_by_at_most_its_rate_times_the_distance_driven() {
    // Two drives of the same random actions with the planner band, with and without the heading
    // reward (k = 20 per metre): the states are the same pixel for pixel, the rewards differ by
    // at most k times the distance each step drove, and a move towards the band's brightest
    // column is paid, one away from it charged.
    let k = 20.0;
    let drive = |heading: f32| {
        let mut trainer = random_planner_drive(|config| config.reward.planner_heading = heading);
        let mut steps = vec![];
        let mut pose = [0.0f32, 0.0];
        let mut state = trainer.observe().to_vec();
        while !trainer.is_finished() {
            let report = trainer.step(0.0).unwrap();
            let moved =
                ((report.pose.x - pose[0]).powi(2) + (report.pose.y - pose[1]).powi(2)).sqrt();
            pose = [report.pose.x, report.pose.y];
            let next = trainer.observe().to_vec();
            steps.push((state, report.action, report.reward, moved));
            state = next;
        }
        steps
    };
    let (with, without) = (drive(k), drive(0.0));
    let width = mdrl_core::FRAME_WIDTH;
    let band = 8 * width..9 * width;
    let (mut towards, mut away) = (0, 0);
    for (step, ((state, action, reward, moved), (plain_state, _, plain_reward, _))) in
        with.iter().zip(&without).enumerate().skip(1)
    {
        assert_eq!(
            state, plain_state,
            "step {step}: the frames are not touched"
        );
        let difference = reward - plain_reward;
        assert!(
            difference.abs() <= k * moved + 1e-4,
            "step {step}: {difference} for a move of {moved} m"
        );
        // A Forward move that drove, with the waypoint shown within 13.5° of the heading
        // (columns 37 to 42) or more than 90° off it (columns 0 to 19 and 60 to 79).
        let brightest = state[band.clone()].iter().position(|&v| v == 1.0);
        if *action != mdrl_core::Action::Discrete(mdrl_core::DiscreteAction::Forward)
            || *moved < 0.04
        {
            continue;
        }
        match brightest {
            Some(c) if (37..=42).contains(&c) => {
                assert!(
                    difference > 0.9 * k * moved,
                    "step {step}: {difference} towards"
                );
                towards += 1;
            }
            Some(c) if !(20..60).contains(&c) => {
                assert!(difference < 0.0, "step {step}: {difference} away");
                away += 1;
            }
            _ => {}
        }
    }
    // A random drive keeps few targets ahead (5 and 60 such moves in this one).
    assert!(
        towards >= 3 && away >= 3,
        "{towards} moves towards, {away} away"
    );
}

/// How often a 400-step random drive in `simple` chose Forward right after a step that ended
/// with a bumper pressed, and how many such steps there were.
fn forward_after_contact(config: RunConfig) -> (usize, usize) {
    let device = cpu_device();
    let mut trainer = Trainer::new(config, body("simple", 4), &device).unwrap();
    let (mut contacts, mut forwards) = (0, 0);
    let mut pressed = false;
    while !trainer.is_finished() {
        let report = trainer.step(0.0).unwrap();
        if pressed {
            contacts += 1;
            forwards += usize::from(!report.action.is_turning());
        }
        pressed = report.bumpers.contains(&true);
    }
    (forwards, contacts)
}

#[test]
fn the_bumper_shield_closes_forward_while_a_bumper_is_pressed() {
    let mut config = random_drive();
    config.steps = 400;
    let (forwards, contacts) = forward_after_contact(config.clone());
    assert!(
        contacts > 10 && forwards > 0,
        "random actions push on against contacts: {forwards} of {contacts}"
    );
    config.actions.bumper_shield = true;
    let (forwards, contacts) = forward_after_contact(config);
    assert!(contacts > 10, "{contacts} steps in contact");
    assert_eq!(forwards, 0, "no Forward while a bumper is pressed");
}

/// How often a 400-step DDPG drive in `simple` gave gas right after a step that ended with a
/// bumper pressed, and how many such steps there were.
fn gas_after_contact(config: RunConfig) -> (usize, usize) {
    let device = cpu_device();
    let mut trainer = Trainer::new(config, body("simple", 4), &device).unwrap();
    let (mut contacts, mut gassed) = (0, 0);
    let mut pressed = false;
    while !trainer.is_finished() {
        let report = trainer.step(0.0).unwrap();
        let mdrl_core::Action::Continuous(action) = report.action else {
            panic!("a DDPG run drives continuous actions");
        };
        if pressed {
            contacts += 1;
            gassed += usize::from(action.gas > 0.0);
        }
        pressed = report.bumpers.contains(&true);
    }
    (gassed, contacts)
}

#[test]
fn the_bumper_shield_closes_ddpgs_gas_while_a_bumper_is_pressed() {
    let mut config = small("explore-ddpg", "simple");
    config.steps = 400;
    // Wide noise around an untrained actor: a drive that meets walls.
    config.ddpg.noise_sigma = 1.0;
    let (gassed, contacts) = gas_after_contact(config.clone());
    assert!(
        contacts > 10 && gassed > 0,
        "noisy actions give gas against contacts: {gassed} of {contacts}"
    );
    config.actions.bumper_shield = true;
    let (gassed, contacts) = gas_after_contact(config);
    assert!(contacts > 10, "{contacts} steps in contact");
    assert_eq!(gassed, 0, "no gas while a bumper is pressed");
}

/// 300 steps of uniformly random actions with the paper's action choice, for a test to turn on
/// only the option it tests.
fn random_drive() -> RunConfig {
    let mut config = small("explore-dqn-n8", "simple");
    config.actions = mdrl_core::ActionConfig::default();
    config.steps = 300;
    config.dqn.epsilon_start = 1.0;
    config.dqn.epsilon_end = 1.0;
    config
}

/// The actions of a 300-step drive in `simple` under `config`.
fn drive_actions(config: RunConfig) -> Vec<mdrl_core::Action> {
    let device = cpu_device();
    let mut trainer = Trainer::new(config, body("simple", 4), &device).unwrap();
    let mut actions = Vec::new();
    while !trainer.is_finished() {
        actions.push(trainer.step(0.0).unwrap().action);
    }
    actions
}

/// The smallest number of steps from a turn to the next opposite turn.
fn shortest_reversal(actions: &[mdrl_core::Action]) -> Option<usize> {
    use mdrl_core::{Action, DiscreteAction};
    let mut last_turn: Option<(DiscreteAction, usize)> = None;
    let mut shortest = None;
    for (i, action) in actions.iter().enumerate() {
        let Action::Discrete(a) = *action else {
            continue;
        };
        if !a.is_turning() {
            continue;
        }
        if let Some((turn, at)) = last_turn
            && turn != a
        {
            shortest = Some(shortest.map_or(i - at, |s: usize| s.min(i - at)));
        }
        last_turn = Some((a, i));
    }
    shortest
}

#[test]
fn a_committed_turn_keeps_the_opposite_turn_closed_but_forward_open() {
    let mut config = random_drive();
    let free = drive_actions(config.clone());
    assert_eq!(
        shortest_reversal(&free),
        Some(1),
        "uniformly random actions reverse at once somewhere"
    );
    config.actions.turn_commit_steps = 4;
    let committed = drive_actions(config);
    let reversal = shortest_reversal(&committed).expect("random actions still reverse");
    assert_eq!(
        reversal, 4,
        "the opposite turn opens 4 steps after a turn, not before"
    );
    // Forward stays open: a turn is followed at once by Forward somewhere.
    assert!(
        committed
            .windows(2)
            .any(|w| w[0].is_turning() && !w[1].is_turning())
    );
}

/// The side of each DDPG step that mostly turns (`None` for one that mostly drives) in a 300-step
/// drive of `simple` whose actions are nearly uniform: noise of σ = 5 on the actor's output,
/// clipped to the action's range.
fn ddpg_turn_sides(turn_commit_steps: u32) -> Vec<Option<mdrl_core::DiscreteAction>> {
    let mut config = small("explore-ddpg", "simple");
    config.steps = 300;
    config.ddpg.noise_sigma = 5.0;
    config.actions.turn_commit_steps = turn_commit_steps;
    drive_actions(config)
        .into_iter()
        .map(|action| match action {
            mdrl_core::Action::Continuous(a) => mdrl_learn::ddpg::turn_side(a),
            other => panic!("a DDPG run drove {other:?}"),
        })
        .collect()
}

/// The smallest number of steps from a step that turns in place to one that turns the other way.
fn shortest_side_reversal(sides: &[Option<mdrl_core::DiscreteAction>]) -> Option<usize> {
    let mut last: Option<(mdrl_core::DiscreteAction, usize)> = None;
    let mut shortest: Option<usize> = None;
    for (i, side) in sides.iter().enumerate() {
        let Some(side) = *side else { continue };
        if let Some((previous, at)) = last
            && previous != side
        {
            shortest = Some(shortest.map_or(i - at, |s| s.min(i - at)));
        }
        last = Some((side, i));
    }
    shortest
}

#[test]
fn a_committed_ddpg_turn_keeps_turning_in_place_to_its_side_but_leaves_driving_open() {
    let free = ddpg_turn_sides(1);
    assert_eq!(
        shortest_side_reversal(&free),
        Some(1),
        "random continuous actions turn one way, then the other at once, somewhere"
    );
    let committed = ddpg_turn_sides(4);
    assert_eq!(
        shortest_side_reversal(&committed),
        Some(4),
        "the other side opens 4 steps after a turn in place, not before"
    );
    // Driving stays open: a turn in place is followed at once by a step that mostly drives.
    assert!(
        committed
            .windows(2)
            .any(|w| w[0].is_some() && w[1].is_none())
    );
}

/// The lengths of the maximal runs of one turn (Left, Left, Left is one run of 3) in a drive.
fn turn_run_lengths(config: RunConfig) -> Vec<usize> {
    let actions = drive_actions(config);
    let mut runs: Vec<usize> = Vec::new();
    for (i, action) in actions.iter().enumerate() {
        if !action.is_turning() {
            continue;
        }
        if i > 0 && actions[i - 1] == *action {
            *runs.last_mut().unwrap() += 1;
        } else {
            runs.push(1);
        }
    }
    // The drive may end inside a hold.
    if actions.last().is_some_and(|a| a.is_turning()) {
        runs.pop();
    }
    runs
}

#[test]
fn a_held_turn_runs_its_whole_hold_before_the_policy_chooses_again() {
    let mut config = random_drive();
    let single = turn_run_lengths(config.clone());
    assert!(
        single.contains(&1),
        "with no hold, uniformly random actions include lone turns: {single:?}"
    );
    config.actions.turn_hold_steps = 3;
    let held = turn_run_lengths(config);
    assert!(held.len() > 10, "random actions turn often: {held:?}");
    assert!(
        held.iter().all(|n| n % 3 == 0),
        "every run of one turn is made of whole holds of 3: {held:?}"
    );
}

#[test]
fn each_step_reports_how_its_action_came_about_and_the_plan_it_saw() {
    use mdrl_learn::Decision;
    let mut config = small("explore-dqn-planner-n1", "simple");
    config.steps = 400;
    let mut trainer = Trainer::new(config, body("simple", 4), &cpu_device()).unwrap();
    trainer.set_learning(false);
    trainer.set_exploration(Some(0.5));
    let reports: Vec<_> = (0..400).map(|_| trainer.step(0.0).unwrap()).collect();
    let mut held_left = 0;
    let (mut random, mut decisions) = (0, 0);
    for (i, report) in reports.iter().enumerate() {
        let action = match report.action {
            mdrl_core::Action::Discrete(a) => a,
            _ => panic!("a DQN acts discretely"),
        };
        match report.decision.expect("a DQN step says how it chose") {
            Decision::Held => {
                assert!(held_left > 0, "step {i}: held with no hold running");
                assert!(action.is_turning(), "step {i}: only turns are held");
                held_left -= 1;
            }
            Decision::Chosen(choice) => {
                assert_eq!(held_left, 0, "step {i}: chose inside a hold of 3");
                assert_eq!(choice.action, action, "step {i}");
                if !choice.random {
                    assert_eq!(choice.best, action, "step {i}: greedy takes the best");
                }
                decisions += 1;
                random += usize::from(choice.random);
                if action.is_turning() {
                    held_left = 2;
                }
            }
        }
    }
    assert!(
        decisions > 100 && (decisions / 4..decisions * 3 / 4).contains(&random),
        "about half of {decisions} decisions drawn at random: {random}"
    );
    // The planner's waypoint, once it has seen floor to go to.
    let bearings: Vec<f32> = reports.iter().filter_map(|r| r.planner_bearing).collect();
    assert!(bearings.len() > 200, "{} of 400 steps", bearings.len());
    assert!(bearings.iter().all(|b| b.abs() <= std::f32::consts::PI));
    // Without the planner there is none.
    let mut plain = Trainer::new(
        small("explore-dqn-novelty-led-n1", "simple"),
        body("simple", 4),
        &cpu_device(),
    )
    .unwrap();
    plain.set_learning(false);
    assert!((0..50).all(|_| plain.step(0.0).unwrap().planner_bearing.is_none()));
}

/// Runs `config` straight and in two halves through a checkpoint, checks they agree, and
/// returns the resumed run's records.
fn resumes_exactly(mut config: RunConfig) -> Vec<mdrl_learn::MetricRecord> {
    let device = cpu_device();
    config.steps = 300;
    config.learning_starts = 50;
    config.metrics_window = 50;
    config.train_every = 1;

    let mut straight = Trainer::new(config.clone(), body("simple", 9), &device).unwrap();
    let mut straight_records = Vec::new();
    while !straight.is_finished() {
        straight_records.extend(straight.step(0.0).unwrap().record);
    }

    let mut first = Trainer::new(config.clone(), body("simple", 9), &device).unwrap();
    let mut records = Vec::new();
    for _ in 0..150 {
        records.extend(first.step(0.0).unwrap().record);
    }
    let checkpoint = first.checkpoint();
    drop(first);
    let mut resumed = Trainer::resume(&checkpoint, body("simple", 12345), &device).unwrap();
    assert_eq!(resumed.steps(), 150);
    while !resumed.is_finished() {
        records.extend(resumed.step(0.0).unwrap().record);
    }

    assert_eq!(resumed.steps(), straight.steps());
    assert_eq!(
        resumed.body().pose(),
        straight.body().pose(),
        "the same path"
    );
    assert_eq!(resumed.exploration(), straight.exploration());
    assert_eq!(
        resumed.replay().to_bytes(),
        straight.replay().to_bytes(),
        "the same replay contents"
    );
    assert_eq!(resumed.frame_stack(), straight.frame_stack());
    let steps: Vec<u64> = records.iter().map(|r| r.step).collect();
    assert_eq!(
        steps,
        (1..=6).map(|i| i * 50).collect::<Vec<u64>>(),
        "no record missing or repeated"
    );
    for (a, b) in records.iter().zip(&straight_records) {
        assert_eq!(a.reward_window, b.reward_window);
        assert!(
            (a.td_loss.unwrap_or(0.0) - b.td_loss.unwrap_or(0.0)).abs() < 1e-4,
            "{a:?} vs {b:?}"
        );
        assert_eq!(a.band_loss.is_some(), b.band_loss.is_some());
        assert!(
            (a.band_loss.unwrap_or(0.0) - b.band_loss.unwrap_or(0.0)).abs() < 1e-4,
            "{a:?} vs {b:?}"
        );
    }
    let n = config.memory.stack_frames;
    let header = mdrl_learn::WeightsHeader {
        algorithm: config.algorithm,
        stack_frames: n,
        ..header()
    };
    let weights = |t: &Trainer<SimBody>| {
        let policy = mdrl_learn::Policy::from_agent(t.agent(), header.clone(), &device);
        policy.act(&vec![0.5; n * 4800]).unwrap().1
    };
    assert_eq!(
        weights(&resumed),
        weights(&straight),
        "the same network outputs"
    );
    records
}

fn header() -> mdrl_learn::WeightsHeader {
    mdrl_learn::WeightsHeader {
        format: 1,
        algorithm: Algorithm::Dqn,
        stack_frames: 8,
        trained_steps: 0,
        world: "simple".into(),
        seed: 0,
        preset: "dqn-n8".into(),
        fusion: Default::default(),
        training: None,
    }
}

/// What a step reports that the outside policy path must reproduce.
fn trace(report: &mdrl_learn::StepReport) -> String {
    format!(
        "{:?} {:?} {} {} {:?}",
        report.action, report.outputs, report.reward, report.collided, report.pose
    )
}

/// The browser's WebGPU path: the state from `observe`, the policy's outputs computed apart
/// from the trainer (here by an exported `Policy`, read back through `outputs_async`), then
/// `step_with`. It must take the very steps `step` takes, learning included, for both agents.
#[test]
fn stepping_with_outside_outputs_is_stepping() {
    use std::pin::pin;
    use std::task::{Context, Poll, Waker};

    for preset in ["dqn-n1", "ddpg"] {
        let config = small(preset, "simple");
        let mut inside = Trainer::new(config.clone(), body("simple", 3), &cpu_device()).unwrap();
        let mut outside = Trainer::new(config, body("simple", 3), &cpu_device()).unwrap();
        for step in 0..60 {
            let expected = inside.step(0.0).unwrap();
            // The policy as exported after the same updates, so acting and learning stay equal.
            let policy = mdrl_learn::Policy::from_agent(
                outside.agent(),
                mdrl_learn::WeightsHeader {
                    algorithm: outside.config().algorithm,
                    stack_frames: outside.config().memory.stack_frames,
                    ..header()
                },
                &cpu_device(),
            );
            let state = outside.observe().to_vec();
            // flex answers at once: one poll gives the outputs.
            let mut read = pin!(policy.outputs_async(&state));
            let Poll::Ready(outputs) = read.as_mut().poll(&mut Context::from_waker(Waker::noop()))
            else {
                panic!("flex's read-back is immediate");
            };
            let got = outside.step_with(outputs.unwrap(), 0.0).unwrap();
            assert_eq!(trace(&got), trace(&expected), "{preset}, step {step}");
        }
        assert_eq!(outside.body().pose(), inside.body().pose(), "{preset}");
    }
}

#[test]
fn outputs_of_the_other_agent_are_refused_before_anything_moves() {
    let mut dqn =
        Trainer::new(small("dqn-n1", "simple"), body("simple", 3), &cpu_device()).unwrap();
    let before = dqn.body().pose();
    let actor = mdrl_core::ContinuousAction::new(0.0, 1.0);
    let refused = dqn.step_with(mdrl_learn::PolicyOutputs::Actor(actor), 0.0);
    assert!(refused.is_err(), "an actor's action given to a DQN run");
    assert_eq!(dqn.steps(), 0);
    assert_eq!(dqn.body().pose(), before);

    let mut ddpg = Trainer::new(small("ddpg", "simple"), body("simple", 3), &cpu_device()).unwrap();
    let refused = ddpg.step_with(mdrl_learn::PolicyOutputs::Q([0.0, 0.0, 1.0]), 0.0);
    assert!(refused.is_err(), "Q values given to a DDPG run");
    assert_eq!(ddpg.steps(), 0);
}

#[test]
fn a_state_of_the_wrong_size_is_refused_by_the_outside_policy_path() {
    use std::pin::pin;
    use std::task::{Context, Poll, Waker};

    let trainer =
        Trainer::new(small("dqn-n1", "simple"), body("simple", 3), &cpu_device()).unwrap();
    let policy = mdrl_learn::Policy::from_agent(
        trainer.agent(),
        mdrl_learn::WeightsHeader {
            stack_frames: 1,
            ..header()
        },
        &cpu_device(),
    );
    let short = vec![0.5; 100];
    let mut read = pin!(policy.outputs_async(&short));
    let Poll::Ready(outputs) = read.as_mut().poll(&mut Context::from_waker(Waker::noop())) else {
        panic!("a refusal is immediate");
    };
    let message = outputs.unwrap_err().to_string();
    assert!(message.contains("100 floats"), "{message}");
}

#[test]
fn a_checkpoint_whose_replay_does_not_fit_its_config_is_refused() {
    // A checkpoint of an n = 8 run whose replay section holds 4-frame states (a damaged or
    // spliced file with a correct checksum) is refused, not left to fail at the first update.
    let device = cpu_device();
    let config = small("dqn-n8", "simple");
    let mut trainer = Trainer::new(config.clone(), body("simple", 1), &device).unwrap();
    for _ in 0..10 {
        trainer.step(0.0).unwrap();
    }
    let bytes = trainer.checkpoint();
    let kind = mdrl_learn::checkpoint::CHECKPOINT;
    let mut container = mdrl_learn::container::Container::from_bytes(&bytes, &kind).unwrap();
    let mut other = mdrl_learn::Replay::new(config.memory.replay_capacity, 4).unwrap();
    other.push_first_frame(&mdrl_core::Frame::zeros());
    container.put("replay", other.to_bytes());
    let spliced = container.to_bytes(&kind);
    let error = match Trainer::resume(&spliced, body("simple", 1), &device) {
        Ok(_) => panic!("a replay of 4-frame states was taken for an 8-frame run"),
        Err(e) => e.to_string(),
    };
    assert!(
        error.contains("4-frame") && error.contains("config"),
        "{error}"
    );
}

#[test]
fn a_checkpoint_snapshot_keeps_its_step_while_the_run_moves_on() {
    // The robot's periodic save takes a snapshot on the control loop and makes its bytes on
    // another thread while the loop drives on: those bytes must be the snapshot's step's.
    let device = cpu_device();
    let mut trainer = Trainer::new(small("dqn-n5", "simple"), body("simple", 6), &device).unwrap();
    for _ in 0..70 {
        trainer.step(0.0).unwrap();
    }
    let snapshot = trainer.checkpoint_snapshot();
    let at_70 = trainer.checkpoint();
    for _ in 0..30 {
        trainer.step(0.0).unwrap();
    }
    assert_ne!(trainer.checkpoint(), at_70, "the run moved on");
    let bytes = std::thread::spawn(move || snapshot.into_bytes())
        .join()
        .unwrap();
    assert!(bytes == at_70, "the snapshot's bytes are step 70's");
    let resumed = Trainer::resume(&bytes, body("simple", 6), &device).unwrap();
    assert_eq!(resumed.steps(), 70);
}

#[test]
fn a_gradient_norm_bound_holds_the_network_back() {
    // 120 steps of dqn-n8 with one update a step from step 40: unclipped, the Q values of a fixed
    // state move; with the gradient cut to a norm of 1e-9 (each weight's share far under Adam's
    // ε of 1e-8) they barely do. Without the clipping wired into the update both would move alike.
    let device = cpu_device();
    let outputs = |max_grad_norm: f32, learn: bool| {
        let mut config = small("dqn-n8", "simple");
        config.dqn.max_grad_norm = max_grad_norm;
        let mut trainer = Trainer::new(config, body("simple", 5), &device).unwrap();
        trainer.set_learning(learn);
        while !trainer.is_finished() {
            trainer.step(0.0).unwrap();
        }
        let policy = mdrl_learn::Policy::from_agent(trainer.agent(), header(), &device);
        policy.act(&vec![0.5; 8 * 4800]).unwrap().1.values()
    };
    let initial = outputs(0.0, false);
    let moved = |q: Vec<f32>| {
        q.iter()
            .zip(&initial)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max)
    };
    let free = moved(outputs(0.0, true));
    let held = moved(outputs(1e-9, true));
    assert!(free > 1e-3, "unclipped, Q moves: {free}");
    assert!(
        held < free / 20.0,
        "clipped, it barely does: {held} against {free}"
    );
}

/// With prioritised replay, a break stored where the ring has wrapped takes over a slot whose
/// move had a priority: the break's must be 0, or it would be drawn and its NaN action learnt.
#[test]
fn a_break_in_a_prioritised_replay_is_never_drawn() {
    let device = cpu_device();
    let mut config = small("explore-dqn-novelty-led-n1", "simple");
    (config.steps, config.learning_starts, config.train_every) = (200, 20, 1);
    config.memory.replay_capacity = 60;
    config.dqn.priority_alpha = 0.6;
    let mut trainer = Trainer::new(config, body("simple", 8), &device).unwrap();
    for _ in 0..100 {
        trainer.step(0.0).unwrap();
    }
    trainer.restart_stream().unwrap();
    let newest = trainer.replay().transitions() - 1;
    let priorities = trainer.priorities().expect("a prioritised run");
    assert_eq!(priorities.priority(newest), 0.0, "the break is not drawn");
    assert!(priorities.priority(newest - 1) > 0.0);
    while !trainer.is_finished() {
        let report = trainer.step(0.0).unwrap();
        assert!(report.td_loss.is_none_or(f32::is_finite), "{report:?}");
    }
}

#[test]
fn a_restarted_stream_starts_a_fresh_memory_and_learns_on_without_crossing_the_break() {
    let device = cpu_device();
    let mut config = small("explore-dqn-n5", "simple");
    config.steps = 200;
    let mut trainer = Trainer::new(config, body("simple", 8), &device).unwrap();
    for _ in 0..100 {
        trainer.step(0.0).unwrap();
    }
    let before = trainer.replay().len();
    trainer.restart_stream().unwrap();
    assert_eq!(trainer.steps(), 100, "no step is counted");
    assert_eq!(trainer.replay().len(), before + 1, "the break is stored");
    let frames: Vec<_> = trainer.frame_stack().newest_first().cloned().collect();
    assert!(
        frames.iter().all(|f| *f == frames[0]),
        "the short-term memory holds the new frame alone"
    );
    let (action, _) = trainer
        .replay()
        .action_reward(trainer.replay().absolute_index(before));
    assert!(action[0].is_nan(), "marked as a break: {action:?}");
    while !trainer.is_finished() {
        let report = trainer.step(0.0).unwrap();
        assert!(report.td_loss.is_none_or(f32::is_finite));
    }
    assert_eq!(trainer.steps(), 200);
}
