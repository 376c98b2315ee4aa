//! The paper's loop (Algorithm 1) as a step-driven trainer over any [`Body`]: one call to
//! [`Trainer::step`] senses, fuses, stacks, acts, drives, rewards, stores and learns once. The
//! same code runs in the command line, on a server thread, on the robot and, acting only, in
//! the browser. Learning is non-episodic: the body is never reset.

use burn::prelude::Device;
use mdrl_core::{
    Action, Body, BodyError, BodyErrorKind, ConfigError, ContinuousAction, DiscreteAction,
    FRAME_LEN, Frame, FrameStack, FrontierPlanner, NoveltyMemory, Pose, Rng, SeenFloor,
    frontier_band, frontier_progress, fusion, planner_band, planner_heading, planner_turn,
    reversal_penalty, reward, visit_band,
};

use crate::ddpg::{self, DdpgAgent};
use crate::dqn::{self, DqnAgent};
use crate::metrics::{MetricAccumulator, MetricRecord, Snapshot, StepSample};
use crate::priorities::Priorities;
use crate::replay::{Batch, Replay};
use crate::run_config::{Algorithm, RunConfig};

/// RNG streams of a run's seed. The body's noise uses the seed itself.
const AGENT_STREAM: u64 = 11;
const INIT_STREAM: u64 = 12;

/// Either agent, behind one loop. (One agent lives per run, so the size of the larger
/// variant costs nothing worth a box.)
#[allow(clippy::large_enum_variant)]
pub enum Agent {
    /// Discrete actions.
    Dqn(DqnAgent),
    /// Continuous actions.
    Ddpg(DdpgAgent),
}

/// What the policy computed for the action it chose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PolicyOutputs {
    /// Q values of Left, Right, Forward.
    Q([f32; 3]),
    /// The actor's noiseless (turn, gas).
    Actor(ContinuousAction),
}

impl PolicyOutputs {
    /// The outputs as plain numbers: the 3 Q values, or turn and gas (how they cross to and
    /// from JavaScript).
    pub fn values(self) -> Vec<f32> {
        match self {
            Self::Q(q) => q.to_vec(),
            Self::Actor(a) => vec![a.turn, a.gas],
        }
    }

    /// The outputs of an `algorithm`'s policy from plain numbers, if there are as many as it
    /// gives (3 for DQN, 2 for DDPG).
    pub fn from_values(algorithm: Algorithm, values: &[f32]) -> Option<Self> {
        match (algorithm, values) {
            (Algorithm::Dqn, &[left, right, forward]) => Some(Self::Q([left, right, forward])),
            (Algorithm::Ddpg, &[turn, gas]) => Some(Self::Actor(ContinuousAction::new(turn, gas))),
            _ => None,
        }
    }
}

/// What one step did.
#[derive(Debug, Clone, PartialEq)]
pub struct StepReport {
    /// Steps taken, this one included.
    pub step: u64,
    /// The action taken.
    pub action: Action,
    /// The policy's outputs for it.
    pub outputs: PolicyOutputs,
    /// Its reward (paper eq. 6).
    pub reward: f32,
    /// Whether its move collided.
    pub collided: bool,
    /// The body's pose after it.
    pub pose: Pose,
    /// The ranges after it, `[left, centre, right]`.
    pub ranges: [f32; 3],
    /// The bumpers pressed after it, `[left, centre, right]`.
    pub bumpers: [bool; 3],
    /// The TD (critic) loss, if the step learned.
    pub td_loss: Option<f32>,
    /// The actor loss, if the step learned and the agent is DDPG.
    pub actor_loss: Option<f32>,
    /// A metrics record, when the step closed a window.
    pub record: Option<MetricRecord>,
    /// How a DQN step's action came about (`None` for DDPG): a held turn, or an ε-greedy
    /// decision with its best open action.
    pub decision: Option<Decision>,
    /// The bearing of the planner's waypoint that the state acted on showed, radians to the
    /// left of the heading (`None` when the planner is off or had nowhere to go).
    pub planner_bearing: Option<f32>,
}

/// How a DQN step's action came about, for traces (`mdrl eval --trace`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Decision {
    /// A held turn went on (`actions.turn_hold_steps`); nothing was chosen.
    Held,
    /// An ε-greedy decision.
    Chosen(dqn::Choice),
}

/// Why a trainer could not start.
#[derive(Debug, Clone, PartialEq)]
pub enum TrainError {
    /// A config field cannot work.
    Config(ConfigError),
    /// The body failed.
    Body(BodyError),
}

impl core::fmt::Display for TrainError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Config(e) => write!(f, "invalid run config: {e}"),
            Self::Body(e) => write!(f, "body: {e}"),
        }
    }
}

impl std::error::Error for TrainError {}

impl From<BodyError> for TrainError {
    fn from(e: BodyError) -> Self {
        Self::Body(e)
    }
}

/// A run of the paper's loop over a body.
pub struct Trainer<B: Body> {
    pub(crate) config: RunConfig,
    pub(crate) body: B,
    pub(crate) agent: Agent,
    pub(crate) replay: Replay,
    /// The replay's priorities, for a DQN drawing by priority (`dqn.priority_alpha`); `None`
    /// for uniform draws.
    pub(crate) priorities: Option<Priorities>,
    pub(crate) stack: FrameStack,
    pub(crate) rng: Rng,
    pub(crate) step: u64,
    pub(crate) metrics: MetricAccumulator,
    pub(crate) distance_m: f64,
    pub(crate) learning: bool,
    /// The cells visited, for the novelty bonus (empty when it is off).
    pub(crate) novelty: NoveltyMemory,
    /// The floor the camera has seen open, for the frontier band (empty when it is off).
    pub(crate) seen: SeenFloor,
    /// The frontier planner's memory and target, for the planner band (empty when it is off).
    pub(crate) planner: FrontierPlanner,
    /// The planner's waypoint bearing as the current state shows it, for the planner heading
    /// reward (`None` when the planner is off or had nowhere to go).
    pub(crate) planner_bearing: Option<f32>,
    /// The last step's action, for the reversal penalty.
    pub(crate) previous_action: Option<Action>,
    /// A turn being held (`actions.turn_hold_steps`) and the steps it still has to run.
    pub(crate) held_turn: Option<(DiscreteAction, u32)>,
    /// The last turn and the steps for which its opposite stays closed
    /// (`actions.turn_commit_steps`).
    pub(crate) committed_turn: Option<(DiscreteAction, u32)>,
    /// Exploration set by hand (a viewer's ε slider), in place of the schedule.
    exploration_override: Option<f32>,
    batch: Batch,
    state: Vec<f32>,
    frame: Frame,
}

impl<B: Body> Trainer<B> {
    /// A new run: fresh networks seeded from the config, an empty replay, and the first frame
    /// sensed to fill the short-term memory. `device` is a plain device (flex).
    pub fn new(config: RunConfig, body: B, device: &Device) -> Result<Self, TrainError> {
        Self::build(config, body, device, None)
    }

    /// [`Trainer::new`], or with `replay` (read from a checkpoint, whose memory it is) in place
    /// of a fresh one: a resume then holds one replay, not an empty one beside the one it read.
    pub(crate) fn build(
        config: RunConfig,
        mut body: B,
        device: &Device,
        replay: Option<Replay>,
    ) -> Result<Self, TrainError> {
        config.validate().map_err(TrainError::Config)?;
        let n = config.memory.stack_frames;
        let mut init_rng = Rng::for_stream(config.seed, INIT_STREAM);
        let agent = match config.algorithm {
            Algorithm::Dqn => {
                Agent::Dqn(DqnAgent::new(config.dqn.clone(), n, device, &mut init_rng))
            }
            Algorithm::Ddpg => Agent::Ddpg(DdpgAgent::new(
                config.ddpg.clone(),
                n,
                device,
                &mut init_rng,
            )),
        };
        let fresh = replay.is_none();
        let mut replay = match replay {
            Some(replay) => replay,
            None => Replay::new(config.memory.replay_capacity, n)
                .map_err(|e| TrainError::Config(e.within("memory")))?,
        };
        let priorities = (config.algorithm == Algorithm::Dqn && config.dqn.prioritised())
            .then(|| Priorities::new(config.memory.replay_capacity, config.dqn.priority_alpha));
        let mut stack = FrameStack::new(n).map_err(|e| TrainError::Config(e.within("memory")))?;
        let sensors = body.sense()?;
        let mut frame = Frame::zeros();
        let novelty = NoveltyMemory::default();
        let mut seen = SeenFloor::default();
        let mut planner = FrontierPlanner::new();
        let pose = body.pose();
        let memories = Memories {
            novelty: &novelty,
            seen: &mut seen,
            planner: &mut planner,
        };
        let planner_bearing =
            fuse_with_visits(&sensors, pose, false, memories, 0, &config, &mut frame);
        stack.push(&frame);
        if fresh {
            replay.push_first_frame(&frame);
        }
        Ok(Self {
            rng: Rng::for_stream(config.seed, AGENT_STREAM),
            config,
            body,
            agent,
            replay,
            priorities,
            stack,
            step: 0,
            metrics: MetricAccumulator::default(),
            distance_m: 0.0,
            learning: true,
            novelty,
            seen,
            planner,
            planner_bearing,
            previous_action: None,
            held_turn: None,
            committed_turn: None,
            exploration_override: None,
            batch: Batch::default(),
            state: vec![0.0; n * FRAME_LEN],
            frame,
        })
    }

    /// The run's config.
    pub fn config(&self) -> &RunConfig {
        &self.config
    }

    /// The body.
    pub fn body(&self) -> &B {
        &self.body
    }

    /// The agent.
    pub fn agent(&self) -> &Agent {
        &self.agent
    }

    /// Mutable access to the agent, to load weights into it.
    pub fn agent_mut(&mut self) -> &mut Agent {
        &mut self.agent
    }

    /// The replay memory.
    pub fn replay(&self) -> &Replay {
        &self.replay
    }

    /// The short-term memory: the current state's frames.
    pub fn frame_stack(&self) -> &FrameStack {
        &self.stack
    }

    /// Steps taken so far.
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// Whether the run has taken all its configured steps.
    pub fn is_finished(&self) -> bool {
        self.step >= self.config.steps
    }

    /// Sets how many steps the run takes in all (to continue a finished run further; the
    /// paper's agent learns for ever).
    pub fn set_step_budget(&mut self, steps: u64) {
        self.config.steps = steps;
    }

    /// Turns learning on or off (off: the policy only acts, e.g. to evaluate frozen weights).
    /// Transitions are stored either way, so learning can resume at once.
    pub fn set_learning(&mut self, learning: bool) {
        self.learning = learning;
    }

    /// Sets the exploration by hand (`Some(ε)` or `Some(σ)`), or back to the run's schedule
    /// (`None`). Meant for watching a policy; a checkpoint does not keep it.
    pub fn set_exploration(&mut self, exploration: Option<f32>) {
        self.exploration_override = exploration.map(|e| e.clamp(0.0, 1.0));
    }

    /// Prioritised replay's β at the current step: `dqn.priority_beta` at the first update,
    /// rising linearly to 1 at the run's last step (Schaul et al. 2016, section 3.4).
    fn priority_beta(&self) -> f32 {
        let start = self.config.learning_starts;
        crate::schedule::linear_schedule(
            self.config.dqn.priority_beta,
            1.0,
            self.config.steps.saturating_sub(start),
            self.step.saturating_sub(start),
        )
    }

    /// The replay's priorities, where the run draws by priority (`dqn.priority_alpha`).
    pub fn priorities(&self) -> Option<&Priorities> {
        self.priorities.as_ref()
    }

    /// Exploration at the current step: ε for DQN, the noise σ for DDPG.
    pub fn exploration(&self) -> f32 {
        if let Some(e) = self.exploration_override {
            return e;
        }
        match &self.agent {
            Agent::Dqn(agent) => agent.config().epsilon(self.step),
            Agent::Ddpg(agent) => agent.config().noise_sigma,
        }
    }

    /// One pass of the paper's loop. `now_s` is the caller's clock in seconds, used only for
    /// the steps-per-second metric (the crate keeps no clock of its own).
    pub fn step(&mut self, now_s: f64) -> Result<StepReport, BodyError> {
        // s_t: the short-term memory already holds the frames up to the last sensing.
        self.stack.write_normalized(&mut self.state);
        let outputs = match &self.agent {
            Agent::Dqn(agent) => PolicyOutputs::Q(agent.q_values(&self.state)),
            Agent::Ddpg(agent) => PolicyOutputs::Actor(agent.policy(&self.state)),
        };
        self.step_with(outputs, now_s)
    }

    /// Starts a new stream of frames after a break: the robot resumed from a checkpoint, or
    /// drives again after a battery pause, in a world that moved on meanwhile. It senses anew,
    /// fills the short-term memory with that one frame (as at the start of a run), forgets the
    /// last action and any held or committed turn, and marks the replay so that no transition
    /// pairs a frame from before with one from after (`Replay::push_break`). No step is taken
    /// or counted.
    pub fn restart_stream(&mut self) -> Result<(), BodyError> {
        let sensors = self.body.sense()?;
        let pose = self.body.pose();
        self.fuse_frame(&sensors, pose, false);
        self.stack = FrameStack::new(self.config.memory.stack_frames)
            .expect("the run's memory size was checked when it started");
        self.stack.push(&self.frame);
        self.replay.push_break(&self.frame);
        // The break's slot held a move's priority until now; it must never be drawn.
        if let Some(priorities) = &mut self.priorities {
            priorities.on_push(&self.replay);
        }
        self.previous_action = None;
        self.held_turn = None;
        self.committed_turn = None;
        Ok(())
    }

    /// Fuses `sensors` into the trainer's frame, with the bands its run has drawn from its own
    /// memories ([`fuse_with_visits`]), and keeps the planner's bearing for the heading reward
    /// of the step that acts on this frame.
    fn fuse_frame(&mut self, sensors: &mdrl_core::RawSensors, pose: Pose, collided: bool) {
        let memories = Memories {
            novelty: &self.novelty,
            seen: &mut self.seen,
            planner: &mut self.planner,
        };
        self.planner_bearing = fuse_with_visits(
            sensors,
            pose,
            collided,
            memories,
            self.step,
            &self.config,
            &mut self.frame,
        );
    }

    /// s_t, the state the next step acts on (`[n, 60, 80]` floats, newest frame first), for a
    /// policy that runs apart from the trainer: the browser's WebGPU forward pass, which reads
    /// its result back asynchronously, then hands it to [`Trainer::step_with`].
    pub fn observe(&mut self) -> &[f32] {
        self.stack.write_normalized(&mut self.state);
        &self.state
    }

    /// One pass of the paper's loop from the policy's outputs for [`Trainer::observe`]'s state,
    /// computed elsewhere: exploration, drive, reward, store and learn are the trainer's, as in
    /// [`Trainer::step`]. Outputs of the other agent's kind (Q values for a DDPG run, an actor's
    /// action for a DQN run) are refused before anything moves.
    pub fn step_with(
        &mut self,
        outputs: PolicyOutputs,
        now_s: f64,
    ) -> Result<StepReport, BodyError> {
        let exploration = self.exploration();
        // What s_t showed of the plan, before this step's view moves it.
        let planner_bearing = self.planner_bearing;
        let (action, stored, decision) = match (&self.agent, outputs) {
            (Agent::Dqn(_), PolicyOutputs::Q(q)) => {
                let (a, decision) = self.discrete_action(q, exploration);
                (Action::Discrete(a), [a.index() as f32, 0.0], Some(decision))
            }
            (Agent::Ddpg(_), PolicyOutputs::Actor(clean)) => {
                let a = self.continuous_action(clean, exploration);
                (Action::Continuous(a), [a.turn, a.gas], None)
            }
            _ => {
                return Err(BodyError::new(
                    BodyErrorKind::Protocol,
                    "policy outputs of the other agent's kind (Q values for DQN, turn and gas for DDPG)",
                ));
            }
        };
        let before = self.body.pose();
        let collided = self
            .body
            .drive(action.to_twist(&self.config.actions))?
            .collided;

        // s_t+1 and r_t (Algorithm 1, lines 35 to 37).
        let sensors = self.body.sense()?;
        let pose = self.body.pose();
        let (rewards, fusion) = (&self.config.reward, &self.config.fusion);
        // Measured on the memory s_t was drawn with, before this step's visit and view.
        let progress = if rewards.frontier_progress > 0.0 {
            let nearest = |at: Pose| {
                frontier_band::nearest_novel_m(at, &self.seen, &self.novelty, self.step, rewards)
            };
            frontier_progress(nearest(before), nearest(pose), rewards)
        } else {
            0.0
        };
        self.step += 1;
        // The visits are kept when the bonus or the progress pays for them or a band shows them.
        // (The planner band shows the planner's own memory, not these visits.)
        let novel = (rewards.novelty_bonus != 0.0
            || rewards.frontier_progress > 0.0
            || fusion.visit_rows > 0
            || fusion.frontier_rows > 0)
            && self.novelty.enter(pose, self.step, rewards);
        let novelty_bonus = if novel { rewards.novelty_bonus } else { 0.0 };
        // Along the waypoint s_t showed (taken before this step's view moves it).
        let heading = planner_heading(before, pose, planner_bearing, rewards)
            + planner_turn(before, pose, planner_bearing, rewards);
        self.fuse_frame(&sensors, pose, collided);
        // Eq. 6, plus the novelty bonus, the frontier progress, the planner heading and the
        // reversal penalty when the run turns them on (all 0 in the paper's reward).
        let reward = reward(sensors.ranges, action, collided, &self.config.reward)
            + novelty_bonus
            + progress
            + heading
            - reversal_penalty(self.previous_action, action, &self.config.reward);
        self.previous_action = Some(action);
        self.stack.push(&self.frame);
        self.replay.push(stored, reward, &self.frame);
        if let Some(priorities) = &mut self.priorities {
            priorities.on_push(&self.replay);
        }
        self.distance_m +=
            f64::from(((pose.x - before.x).powi(2) + (pose.y - before.y).powi(2)).sqrt());

        // Long-term memory: learn from a sampled batch (lines 38 to 40, or 53 to 58).
        let (mut td_loss, mut actor_loss, mut band_loss) = (None, None, None);
        if self.learning
            && self.step >= self.config.learning_starts
            && self.step.is_multiple_of(self.config.train_every)
        {
            // DQN's targets may take multi-step returns (`dqn.n_step`); DDPG's take one step.
            let (steps, gamma) = match &self.agent {
                Agent::Dqn(_) => (self.config.dqn.n_step, self.config.dqn.gamma),
                Agent::Ddpg(_) => (1, self.config.ddpg.gamma),
            };
            // Uniform draws (the paper's), or by priority ([`crate::priorities`]), whose
            // importance weights go with the batch.
            let beta = self.priority_beta();
            let drawn = match &self.priorities {
                None => {
                    self.replay.sample_returns(
                        &mut self.rng,
                        self.config.batch_size(),
                        &mut self.batch,
                        steps,
                        gamma,
                    );
                    None
                }
                Some(priorities) => {
                    let draw = priorities.draw(
                        &mut self.rng,
                        self.config.batch_size(),
                        &self.replay,
                        beta,
                    );
                    self.replay
                        .fill_returns(&draw.indices, &mut self.batch, steps, gamma);
                    self.batch.weights = draw.weights;
                    Some(draw.indices)
                }
            };
            if matches!(self.agent, Agent::Dqn(_)) && self.config.dqn.mirror {
                crate::mirror::mirror_odd_transitions(
                    &mut self.batch,
                    self.config.memory.stack_frames,
                );
            }
            if self.config.actions.bumper_shield {
                self.batch
                    .mark_forward_closed(self.config.memory.stack_frames, &self.config.fusion);
            }
            match &mut self.agent {
                Agent::Dqn(agent) => {
                    let losses = agent.learn(&mut self.batch);
                    (td_loss, band_loss) = (Some(losses.td), losses.band);
                    if let (Some(priorities), Some(indices)) = (&mut self.priorities, drawn) {
                        priorities.update(&indices, &losses.td_errors);
                    }
                }
                Agent::Ddpg(agent) => {
                    let (critic, actor) = agent.learn(&mut self.batch);
                    (td_loss, actor_loss) = (Some(critic), Some(actor));
                }
            }
        }

        self.metrics.add(
            StepSample {
                reward,
                collided,
                turned: action.is_turning(),
                td_loss,
                actor_loss,
                band_loss,
            },
            now_s,
        );
        let record = (self.step.is_multiple_of(self.config.metrics_window)).then(|| {
            let snapshot = Snapshot {
                step: self.step,
                coverage: self.body.coverage().unwrap_or(0.0),
                distance_m: self.distance_m as f32,
                epsilon: self.exploration(),
                now_s,
            };
            self.metrics.finish_window(snapshot)
        });
        Ok(StepReport {
            step: self.step,
            action,
            outputs,
            reward,
            collided,
            pose,
            ranges: sensors.ranges,
            bumpers: sensors.bumpers,
            td_loss,
            actor_loss,
            record,
            decision,
            planner_bearing,
        })
    }

    /// The DQN's action: the held turn while one runs, else ε-greedy on `q` (Algorithm 1, line
    /// 33) with the opposite of a committed turn closed; a new turn starts a hold or a
    /// commitment when `actions.turn_hold_steps` or `turn_commit_steps` is above 1.
    fn discrete_action(&mut self, q: [f32; 3], epsilon: f32) -> (DiscreteAction, Decision) {
        if let Some((action, left)) = self.held_turn {
            self.held_turn = (left > 1).then_some((action, left - 1));
            return (action, Decision::Held);
        }
        let mut closed = [false; 3];
        if let Some(opposite) = self
            .committed_turn
            .and_then(|(turn, _)| turn.opposite_turn())
        {
            closed[opposite.index()] = true;
        }
        // self.frame is the newest frame of s_t.
        if self.config.actions.bumper_shield
            && fusion::shows_contact(self.frame.as_bytes(), &self.config.fusion)
        {
            closed[DiscreteAction::Forward.index()] = true;
        }
        let choice = dqn::choose_without(q, closed, epsilon, &mut self.rng);
        let action = choice.action;
        let (hold, commit) = (
            self.config.actions.turn_hold_steps,
            self.config.actions.turn_commit_steps,
        );
        if action.is_turning() && hold > 1 {
            self.held_turn = Some((action, hold - 1));
        }
        self.committed_turn = next_commitment(
            self.committed_turn,
            action.is_turning().then_some(action),
            commit,
        );
        (action, Decision::Chosen(choice))
    }

    /// The DDPG's action: μ(s) plus the exploration noise (Algorithm 1, line 48), its gas closed
    /// at a contact by the bumper shield, then held to the side of a committed turn when
    /// `actions.turn_commit_steps` is above 1 (an action that mostly turns starts or renews the
    /// commitment).
    fn continuous_action(&mut self, clean: ContinuousAction, sigma: f32) -> ContinuousAction {
        let a = ddpg::explore(clean, sigma, &mut self.rng);
        // self.frame is the newest frame of s_t.
        let contact = self.config.actions.bumper_shield
            && fusion::shows_contact(self.frame.as_bytes(), &self.config.fusion);
        let a = ddpg::shield_gas(a, contact);
        let commit = self.config.actions.turn_commit_steps;
        if commit <= 1 {
            return a;
        }
        let a = ddpg::commit_turn(a, self.committed_turn.map(|(side, _)| side));
        self.committed_turn = next_commitment(self.committed_turn, ddpg::turn_side(a), commit);
        a
    }
}

/// The turn commitment after a step (`actions.turn_commit_steps`, DQN and DDPG alike): a step
/// that turned to a side (`turned`) commits to it for `commit` steps, itself included; any other
/// step uses up one step of the current commitment.
fn next_commitment(
    current: Option<(DiscreteAction, u32)>,
    turned: Option<DiscreteAction>,
    commit: u32,
) -> Option<(DiscreteAction, u32)> {
    match turned {
        Some(side) if commit > 1 => Some((side, commit - 1)),
        _ => current.and_then(|(side, left)| (left > 1).then_some((side, left - 1))),
    }
}

/// The memories the bands of the fused frame are drawn from: the cells visited (the visit and
/// frontier bands), the floor seen open (the frontier band) and the frontier planner's (the
/// planner band).
struct Memories<'a> {
    novelty: &'a NoveltyMemory,
    seen: &'a mut SeenFloor,
    planner: &'a mut FrontierPlanner,
}

/// The fused frame of `sensors` (paper Algorithm 1) with the visit band
/// (`mdrl_core::visit_band`), the frontier band (`mdrl_core::frontier_band`) and the planner
/// band (`mdrl_core::planner_band`) drawn over its top rows when the run has them, for a body at
/// `pose` after step `step` whose last move `collided` or not. The memories of seen floor and
/// the planner's take in what `sensors` show first. Gives the bearing of the planner's waypoint
/// (`None` when the planner is off or has nowhere to go).
fn fuse_with_visits(
    sensors: &mdrl_core::RawSensors,
    pose: Pose,
    collided: bool,
    memories: Memories<'_>,
    step: u64,
    config: &RunConfig,
    frame: &mut Frame,
) -> Option<f32> {
    let (fusion, reward) = (&config.fusion, &config.reward);
    let Memories {
        novelty,
        seen,
        planner,
    } = memories;
    fusion::fuse_into(sensors, fusion, frame);
    visit_band::draw(frame, sensors, pose, novelty, step, fusion, reward);
    // The seen floor is kept when the frontier band shows it or the progress pays for it.
    if fusion.frontier_rows > 0 || reward.frontier_progress > 0.0 {
        seen.see(sensors, pose, fusion, reward);
        frontier_band::draw(frame, pose, seen, novelty, step, fusion, reward);
    }
    // The planner plans only for its band and the rewards that pay for following it.
    if fusion.planner_rows == 0 && reward.planner_heading == 0.0 && reward.planner_turn == 0.0 {
        return None;
    }
    // Re-targeting is the run's setting, not the planner's memory: set here, where the planner
    // is driven, it holds for a fresh run and a resumed one alike.
    planner.set_retarget(fusion.planner_retarget);
    let bearing = planner.observe(sensors, pose, collided);
    planner_band::draw(frame, bearing, fusion);
    bearing
}
