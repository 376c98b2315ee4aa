//! Configuration of the robot, its sensors, fusion, reward, actions and short-term memory.
//! Every default is the paper's value or the decision SPEC.md records for it; every struct
//! reads from JSON with missing fields taking their default and unknown fields refused.

use serde::{Deserialize, Serialize};

use crate::frame::{FRAME_HEIGHT, FRAME_WIDTH};
use crate::frame_stack::MAX_STACK_FRAMES;

pub use crate::config_error::ConfigError;

fn positive(field: &str, value: f32) -> Result<(), ConfigError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ConfigError::new(
            field,
            format!("must be a positive number, got {value}"),
        ))
    }
}

fn non_negative(field: &str, value: f32) -> Result<(), ConfigError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(ConfigError::new(
            field,
            format!("must be a number ≥ 0, got {value}"),
        ))
    }
}

/// The Kobuki base (SPEC section 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RobotConfig {
    /// Radius of the round body in metres (Kobuki: 0.177).
    pub radius_m: f32,
    /// Distance between the two drive wheels in metres (Kobuki: 0.230).
    pub wheel_separation_m: f32,
    /// Height of the body with its sensors in metres: shapes whose underside is higher (a
    /// table top) do not block it (decided: 0.45, a Turtlebot 2 with its camera).
    pub height_m: f32,
    /// Length of one control period in seconds (SPEC section 1, decided: 0.2 s, 5 Hz).
    pub control_period_s: f32,
    /// Fastest a wheel turns, in m/s (Kobuki: 0.7); faster twists are scaled down keeping
    /// their curvature.
    pub max_wheel_speed_mps: f32,
}

impl Default for RobotConfig {
    fn default() -> Self {
        Self {
            radius_m: 0.177,
            wheel_separation_m: 0.230,
            height_m: 0.45,
            control_period_s: 0.2,
            max_wheel_speed_mps: 0.7,
        }
    }
}

impl RobotConfig {
    /// Checks that every field can work.
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("radius_m", self.radius_m)?;
        positive("wheel_separation_m", self.wheel_separation_m)?;
        positive("height_m", self.height_m)?;
        positive("control_period_s", self.control_period_s)?;
        positive("max_wheel_speed_mps", self.max_wheel_speed_mps)
    }
}

/// The depth camera (SPEC section 2). The image size is fixed at 80×60 by the networks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CameraConfig {
    /// Height of the optical centre above the floor in metres (decided: 0.30).
    pub height_m: f32,
    /// How far ahead of the body's centre the optical centre sits, in metres (decided: the
    /// front edge, 0.177, where the IR sensors sit too, so both measure from the same place).
    pub forward_offset_m: f32,
    /// Horizontal field of view in degrees (58).
    pub horizontal_fov_deg: f32,
    /// Vertical field of view in degrees (45).
    pub vertical_fov_deg: f32,
    /// Nearest z-depth with a reading, metres (0.5); nearer reads 0.
    pub min_range_m: f32,
    /// Farthest z-depth with a reading, metres (5.0); farther reads 0.
    pub max_range_m: f32,
}

impl Default for CameraConfig {
    fn default() -> Self {
        Self {
            height_m: 0.30,
            forward_offset_m: 0.177,
            horizontal_fov_deg: 58.0,
            vertical_fov_deg: 45.0,
            min_range_m: 0.5,
            max_range_m: 5.0,
        }
    }
}

impl CameraConfig {
    /// Checks that every field can work.
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("height_m", self.height_m)?;
        non_negative("forward_offset_m", self.forward_offset_m)?;
        for (field, fov) in [
            ("horizontal_fov_deg", self.horizontal_fov_deg),
            ("vertical_fov_deg", self.vertical_fov_deg),
        ] {
            if !(fov.is_finite() && fov > 0.0 && fov < 170.0) {
                return Err(ConfigError::new(
                    field,
                    format!("must be in (0, 170) degrees, got {fov}"),
                ));
            }
        }
        non_negative("min_range_m", self.min_range_m)?;
        positive("max_range_m", self.max_range_m)?;
        if self.min_range_m >= self.max_range_m {
            return Err(ConfigError::new(
                "max_range_m",
                "must be greater than min_range_m",
            ));
        }
        Ok(())
    }
}

/// The three IR range sensors (SPEC section 2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RangeSensorConfig {
    /// Height of the sensors above the floor in metres (0.10).
    pub height_m: f32,
    /// Mounting angles in degrees, counter-clockwise from straight ahead, ordered left,
    /// centre, right (+30, 0, −30). Each sensor sits on the body's rim at its angle.
    pub angles_deg: [f32; 3],
    /// Longest reading in metres (2.0); nothing nearer reads as this value.
    pub max_range_m: f32,
}

impl Default for RangeSensorConfig {
    fn default() -> Self {
        Self {
            height_m: 0.10,
            angles_deg: [30.0, 0.0, -30.0],
            max_range_m: 2.0,
        }
    }
}

impl RangeSensorConfig {
    /// Checks that every field can work.
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("height_m", self.height_m)?;
        positive("max_range_m", self.max_range_m)?;
        for (i, angle) in self.angles_deg.iter().enumerate() {
            if !(angle.is_finite() && angle.abs() <= 90.0) {
                return Err(ConfigError::new(
                    format!("angles_deg[{i}]"),
                    format!("must be within ±90 degrees, got {angle}"),
                ));
            }
        }
        Ok(())
    }
}

/// Sensor fusion (paper Algorithm 1, SENSOR_FUSION; SPEC section 3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(default, deny_unknown_fields)]
pub struct FusionConfig {
    /// A range reading under this many metres replaces its whole band (0.5, the camera's
    /// near limit).
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
    pub threshold_m: f32,
    /// Widths in columns of the left, centre and right bands (27 | 26 | 27, decided); they
    /// must add up to 80.
    #[cfg_attr(feature = "openapi", schema(min_items = 3, max_items = 3))]
    pub band_columns: [usize; 3],
    /// Also write a pressed bumper into its band, as a range of 0 (our extension, off in the
    /// paper's presets; docs/DECISIONS.md). A contact at the body's side blocks Forward while
    /// the image looks open; with this on, the state shows it.
    pub bumpers: bool,
    /// Encode a camera pixel with no reading as the farthest depth (byte 255) instead of 0
    /// (our extension, off in the paper's presets; docs/DECISIONS.md). The camera returns
    /// nothing both nearer than 0.5 m and beyond 5 m; with 0 for both, a long open view in a
    /// large room reads like a wall at the lens, or like a pressed bumper. The near case is
    /// the IR sensors' and bumpers' to show, and they still write their bands as before.
    pub no_reading_as_far: bool,
    /// Rows at the top of the frame that show where the body has been instead of depth: the
    /// visit band of `crate::visit_band` (our extension, 0 = off in the paper's presets;
    /// docs/DECISIONS.md). At most [`MAX_VISIT_ROWS`].
    #[cfg_attr(feature = "openapi", schema(minimum = 0, maximum = 15))]
    pub visit_rows: usize,
    /// Rows below the visit band that show, all around the body, how near floor it has seen
    /// and not entered lies: the frontier band of `crate::frontier_band` (our extension, 0 =
    /// off in the paper's presets; docs/DECISIONS.md, "The frontier band"). With the visit
    /// band, at most [`MAX_VISIT_ROWS`] in all.
    #[cfg_attr(feature = "openapi", schema(minimum = 0, maximum = 15))]
    pub frontier_rows: usize,
    /// Rows below the frontier band that show the direction of a frontier planner's path: where
    /// a breadth-first search over the floor the camera has shown open would steer next, to the
    /// uncovered floor the body can reach soonest (the planner band of `crate::planner_band`;
    /// our extension, 0 = off in every preset; docs/DECISIONS.md, "The planner band"). With
    /// the visit and frontier bands, at most [`MAX_VISIT_ROWS`] in all.
    #[cfg_attr(feature = "openapi", schema(minimum = 0, maximum = 15))]
    pub planner_rows: usize,
    /// Let the planner drop the target it keeps for one that is cheaper, from where the body
    /// now is, by more than one cell's drive (`crate::frontier_planner`; our extension, off in
    /// every preset; docs/DECISIONS.md, "Re-targeting the planner"). A policy that steers
    /// itself turns the body away from the planner's target, which then stays behind the body
    /// until it is given up. No effect while the planner is off (no planner band and no
    /// planner heading reward).
    pub planner_retarget: bool,
    /// Show each column's clearance, not the camera's depth, where it is nearer: how far a
    /// disc of this radius (metres) could drive from the body's centre along the column
    /// before touching what the camera's level row and the IR sensors see, so that a gap
    /// narrower than the body looks closed (`crate::clearance`; our extension, 0 = off in every
    /// preset; docs/DECISIONS.md, "The clearance view"). At most 1 m.
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0, maximum = 1.0))]
    pub clearance_radius_m: f32,
    /// With the clearance view on, the visit and frontier bands too look along each column
    /// no farther than its clearance, so that they do not show new floor beyond a gap the body
    /// cannot pass (off in every preset; docs/DECISIONS.md, "The clearance view").
    pub clearance_in_bands: bool,
}

/// The most rows the visit band may take (a quarter of the image): the rest must stay depth.
pub const MAX_VISIT_ROWS: usize = FRAME_HEIGHT / 4;

impl Default for FusionConfig {
    fn default() -> Self {
        Self {
            threshold_m: 0.5,
            band_columns: [27, 26, 27],
            bumpers: false,
            no_reading_as_far: false,
            visit_rows: 0,
            frontier_rows: 0,
            planner_rows: 0,
            planner_retarget: false,
            clearance_radius_m: 0.0,
            clearance_in_bands: false,
        }
    }
}

impl FusionConfig {
    /// Checks that every field can work.
    pub fn validate(&self) -> Result<(), ConfigError> {
        non_negative("threshold_m", self.threshold_m)?;
        // Checked: widths near usize::MAX must be refused here, not overflow later.
        let total = self
            .band_columns
            .iter()
            .try_fold(0usize, |sum, &w| sum.checked_add(w));
        if total != Some(FRAME_WIDTH) || self.band_columns.contains(&0) {
            return Err(ConfigError::new(
                "band_columns",
                format!(
                    "must be three non-zero widths adding up to {FRAME_WIDTH}, got {:?}",
                    self.band_columns
                ),
            ));
        }
        if self.visit_rows > MAX_VISIT_ROWS {
            return Err(ConfigError::new(
                "visit_rows",
                format!(
                    "must be from 0 to {MAX_VISIT_ROWS} (a quarter of the image), got {}",
                    self.visit_rows
                ),
            ));
        }
        if !(self.clearance_radius_m.is_finite() && (0.0..=1.0).contains(&self.clearance_radius_m))
        {
            return Err(ConfigError::new(
                "clearance_radius_m",
                format!(
                    "must be from 0 (off) to 1 metre, got {}",
                    self.clearance_radius_m
                ),
            ));
        }
        if self.frontier_rows > MAX_VISIT_ROWS - self.visit_rows {
            return Err(ConfigError::new(
                "frontier_rows",
                format!(
                    "with visit_rows {} may be from 0 to {} (the two bands take at most {MAX_VISIT_ROWS} rows, a quarter of the image), got {}",
                    self.visit_rows,
                    MAX_VISIT_ROWS - self.visit_rows,
                    self.frontier_rows
                ),
            ));
        }
        let above = self.visit_rows + self.frontier_rows;
        if self.planner_rows > MAX_VISIT_ROWS - above {
            return Err(ConfigError::new(
                "planner_rows",
                format!(
                    "with visit_rows {} and frontier_rows {} may be from 0 to {} (the three bands take at most {MAX_VISIT_ROWS} rows, a quarter of the image), got {}",
                    self.visit_rows,
                    self.frontier_rows,
                    MAX_VISIT_ROWS - above,
                    self.planner_rows
                ),
            ));
        }
        Ok(())
    }

    /// The rows at the top of the frame that the visit, frontier and planner bands take,
    /// where the frame shows no depth.
    pub fn overlay_rows(&self) -> usize {
        self.visit_rows
            .saturating_add(self.frontier_rows)
            .saturating_add(self.planner_rows)
    }
}

/// The reward of paper eq. 6 (SPEC section 5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(default, deny_unknown_fields)]
pub struct RewardConfig {
    /// Range readings are divided by this many metres to scale them to [0, 1] (2.0: the paper
    /// scales [0, 200] cm to [0, 1]).
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub range_scale_m: f32,
    /// Weight of eq. 6's motion term, `A_forward − A_turning` (1 in the paper's reward). For a
    /// discrete policy the term puts 2 a step between Forward and a turn, so over the 5 Forward
    /// steps that cross a 0.25 m floor cell it is worth 10, twice a novelty bonus of 5 for
    /// entering it: driving pays more than new floor does, and the learnt policies' lead over
    /// `wander` is distance (sweeps/FINDINGS.md). Below 1 the bonus outweighs it
    /// (docs/DECISIONS.md, "The motion term's weight").
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
    pub motion_weight: f32,
    /// Subtracted on a step whose move collided. 0 in the paper's reward.
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
    pub collision_penalty: f32,
    /// A continuous action's `A_turning`: this times |turn|. 0 in the paper's reward (SPEC
    /// section 5), where turning costs a continuous policy nothing, so full gas with a steady
    /// turn, a tight circle that never collides, earns the most (docs/EARLY_RUNS.md, "Pixel
    /// DDPG"). Discrete turns cost 1 whatever this is.
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
    pub continuous_turn_penalty: f32,
    /// Added on a step that enters a floor cell the body has not been in for
    /// `novelty_window_steps` steps (or never): a count-free novelty bonus the real robot can
    /// compute too, from its odometry (`crate::novelty`). 0 in the paper's reward.
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
    pub novelty_bonus: f32,
    /// Side of a novelty cell, metres (0.25, the coverage grid's).
    #[cfg_attr(feature = "openapi", schema(minimum = 0.01))]
    pub novelty_cell_m: f32,
    /// A cell last entered more than this many steps ago is novel again; 0: only cells never
    /// entered are. A window keeps the bonus alive in a run that is never reset, where the
    /// training room is soon covered once.
    #[cfg_attr(feature = "openapi", schema(minimum = 0))]
    pub novelty_window_steps: u64,
    /// Subtracted on a step that turns the other way from the step before (Left right after
    /// Right, or Right after Left; discrete actions only). A DQN that dithers between the two
    /// turns in a corner stays there for ever (`mdrl eval --trace`, docs/RESULTS.md); the
    /// hand-written wanderer commits to a direction for a few steps. 0 in the paper's reward.
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
    pub reversal_penalty: f32,
    /// Paid per metre a step brings the body nearer to the nearest floor the camera has seen
    /// open and the body has not entered within the novelty window (`crate::frontier_band`),
    /// measured on the memory as it was when the action was chosen, so the step that enters
    /// that floor is paid in full and no later change of the memory is paid at all. The
    /// novelty bonus pays for new floor only once the body is on it; at γ = 0.9 a cell 2 m
    /// off is worth 0.9⁴⁰ of its bonus, and this pays for heading there on every step of the
    /// way (docs/DECISIONS.md, "Progress towards new floor"). 0 in the paper's reward.
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
    pub frontier_progress: f32,
    /// Paid per metre a step drives the body in the direction of the frontier planner's
    /// waypoint as the state it acted on showed it (`crate::frontier_planner`, the direction
    /// the planner band draws), charged per metre driven away from it; nothing where the
    /// planner had nowhere to go. At 20, a Forward step (0.05 m) straight at the waypoint earns
    /// 1, as much as eq. 6 pays for Forward. The planner band shows where new floor can be
    /// reached, and a network that was paid only for new floor did not follow it
    /// (docs/DECISIONS.md, "Following the planner"). 0 in every preset.
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
    pub planner_heading: f32,
    /// Paid per radian a step turns the body towards the frontier planner's waypoint as the
    /// state it acted on showed it (the waypoint's bearing after the step, taken as that
    /// bearing less the turn, nearer to 0), charged per radian it turns away; nothing where
    /// the planner had nowhere to go or the heading did not change. `planner_heading` pays
    /// only for displacement, so a turn in place towards a waypoint 90° off earns nothing for
    /// the 8 steps it takes while eq. 6 pays 2 a step more for Forward, and at γ = 0.9 the
    /// drive along the plan after them is worth less than that: a policy that chooses every
    /// step drove past the doorways the plan pointed through (docs/DECISIONS.md, "Turning
    /// towards the plan"). At 10, a turn step (0.2 rad) straight towards the waypoint earns 2,
    /// what eq. 6's motion term puts between Forward and a turn. 0 in every preset.
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
    pub planner_turn: f32,
}

impl Default for RewardConfig {
    fn default() -> Self {
        Self {
            range_scale_m: 2.0,
            motion_weight: 1.0,
            collision_penalty: 0.0,
            continuous_turn_penalty: 0.0,
            novelty_bonus: 0.0,
            novelty_cell_m: 0.25,
            novelty_window_steps: 0,
            reversal_penalty: 0.0,
            frontier_progress: 0.0,
            planner_heading: 0.0,
            planner_turn: 0.0,
        }
    }
}

impl RewardConfig {
    /// Checks that every field can work.
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("range_scale_m", self.range_scale_m)?;
        non_negative("motion_weight", self.motion_weight)?;
        non_negative("collision_penalty", self.collision_penalty)?;
        non_negative("continuous_turn_penalty", self.continuous_turn_penalty)?;
        non_negative("novelty_bonus", self.novelty_bonus)?;
        non_negative("reversal_penalty", self.reversal_penalty)?;
        non_negative("frontier_progress", self.frontier_progress)?;
        non_negative("planner_heading", self.planner_heading)?;
        non_negative("planner_turn", self.planner_turn)?;
        positive("novelty_cell_m", self.novelty_cell_m)?;
        if self.novelty_cell_m < 0.01 {
            return Err(ConfigError::new(
                "novelty_cell_m",
                "must be at least 0.01 m (a finer grid would only count odometry noise)",
            ));
        }
        Ok(())
    }
}

/// The longest [`ActionConfig::turn_hold_steps`] and [`ActionConfig::turn_commit_steps`].
pub const MAX_TURN_HOLD_STEPS: u32 = 32;

/// How actions become velocity commands (SPEC section 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(default, deny_unknown_fields)]
pub struct ActionConfig {
    /// Speed of the discrete `Forward` action, m/s (0.25).
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub forward_speed_mps: f32,
    /// Turn rate of the discrete `Left`/`Right` actions, rad/s, turning in place (1.0).
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub turn_rate_radps: f32,
    /// Linear speed at continuous gas = 1, m/s (0.30).
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub max_linear_mps: f32,
    /// Turn rate at continuous turn = ±1, rad/s (1.5).
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub max_angular_radps: f32,
    /// A discrete turn the policy chooses is held for this many control steps before the policy
    /// chooses again (1: every step is chosen, the paper's loop). Each held step is still a
    /// transition of its own in the replay. Our extension: a DQN that dithers between Left and
    /// Right in a narrow gap stays there for ever (docs/RESULTS.md), while the hand-written
    /// wanderer, which commits to 2 to 9 steps of one turn, gets out. DQN only: a DDPG run
    /// takes 1.
    #[cfg_attr(feature = "openapi", schema(minimum = 1, maximum = 32))]
    pub turn_hold_steps: u32,
    /// For this many control steps after a discrete turn (that step included), the opposite
    /// turn is not chosen: the policy picks the better of the same turn and Forward (and ε's
    /// random choice is drawn from those two). 1: every action is open every step, the paper's
    /// loop. Our extension: unlike a hold, it leaves Forward open at every step. The
    /// development sweep `dev-hold` found a held turn carried a policy past the headings where
    /// Forward was best, to where turning back looked best, and so on for ever
    /// (docs/DECISIONS.md). For DDPG, an action that mostly turns (its turn outweighs its gas)
    /// commits to its side, and while committed an action that mostly turns the other way is
    /// driven as the same turn towards the committed side; one that mostly drives keeps its
    /// steering (`mdrl_learn::ddpg::commit_turn`).
    #[cfg_attr(feature = "openapi", schema(minimum = 1, maximum = 32))]
    pub turn_commit_steps: u32,
    /// Forward is closed while the newest fused frame shows a contact: a band that a pressed
    /// bumper wrote as 0 ([`crate::fusion::shows_contact`]). A pressed bumper means something
    /// touches the front half of the body, where Forward is blocked whatever it does (the
    /// simulator's bumpers, like the Kobuki's, are exactly that), so the policy is left to
    /// choose its turn. The learning target leaves Forward out of the next state's choice too.
    /// Needs `fusion.bumpers` and `fusion.no_reading_as_far` (without them a zero band can also
    /// be the camera's blind spot). Off in the paper's presets. Our extension: with the turns
    /// committed, the development world's policies drove into a contact and pushed against it
    /// for thousands of steps (docs/DECISIONS.md). For DDPG the shield closes the gas: the
    /// actor's turn is driven with no forward speed, so it turns in place, and the learning
    /// target and the actor's update take the gas as 0 where it is closed.
    pub bumper_shield: bool,
}

impl Default for ActionConfig {
    fn default() -> Self {
        Self {
            forward_speed_mps: 0.25,
            turn_rate_radps: 1.0,
            max_linear_mps: 0.30,
            max_angular_radps: 1.5,
            turn_hold_steps: 1,
            turn_commit_steps: 1,
            bumper_shield: false,
        }
    }
}

impl ActionConfig {
    /// Checks that every field can work.
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("forward_speed_mps", self.forward_speed_mps)?;
        positive("turn_rate_radps", self.turn_rate_radps)?;
        positive("max_linear_mps", self.max_linear_mps)?;
        positive("max_angular_radps", self.max_angular_radps)?;
        for (field, value) in [
            ("turn_hold_steps", self.turn_hold_steps),
            ("turn_commit_steps", self.turn_commit_steps),
        ] {
            if !(1..=MAX_TURN_HOLD_STEPS).contains(&value) {
                return Err(ConfigError::new(
                    field,
                    format!(
                        "must be from 1 to {MAX_TURN_HOLD_STEPS} (at 1 rad/s, \
                         {MAX_TURN_HOLD_STEPS} steps turn more than a full circle), got {value}"
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// Short- and long-term memory sizes (paper section 2.5; SPEC sections 4 and 6).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(default, deny_unknown_fields)]
pub struct MemoryConfig {
    /// n, the fused frames stacked into one state, newest first (8, the paper's choice; 1 to
    /// 16).
    #[cfg_attr(feature = "openapi", schema(minimum = 1, maximum = 16))]
    pub stack_frames: usize,
    /// Transitions kept in the replay memory (50,000 for discrete actions, 20,000 for
    /// continuous).
    #[cfg_attr(feature = "openapi", schema(minimum = 2, maximum = 1000000))]
    pub replay_capacity: usize,
}

impl Default for MemoryConfig {
    fn default() -> Self {
        Self {
            stack_frames: 8,
            replay_capacity: 50_000,
        }
    }
}

impl MemoryConfig {
    /// Checks that every field can work.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !(1..=MAX_STACK_FRAMES).contains(&self.stack_frames) {
            return Err(ConfigError::new(
                "stack_frames",
                format!(
                    "must be from 1 to {MAX_STACK_FRAMES}, got {}",
                    self.stack_frames
                ),
            ));
        }
        if self.replay_capacity < 2 {
            return Err(ConfigError::new(
                "replay_capacity",
                format!("must be at least 2, got {}", self.replay_capacity),
            ));
        }
        if self.replay_capacity > MAX_REPLAY_CAPACITY {
            return Err(ConfigError::new(
                "replay_capacity",
                format!(
                    "must be at most {MAX_REPLAY_CAPACITY} transitions (a replay of {:.1} GB; \
                     the paper's 50,000 take 0.24 GB), got {}",
                    Self::replay_bytes_of(MAX_REPLAY_CAPACITY, MAX_STACK_FRAMES) as f64 / 1e9,
                    self.replay_capacity
                ),
            ));
        }
        Ok(())
    }

    /// Bytes the replay memory of this config holds: every frame once (the ring of
    /// `replay_capacity + stack_frames` frames of 80×60 bytes), an action (two f32) and a reward
    /// (one f32) per transition. Valid configs stay far from overflow.
    pub fn replay_bytes(&self) -> u64 {
        Self::replay_bytes_of(self.replay_capacity, self.stack_frames)
    }

    fn replay_bytes_of(capacity: usize, stack: usize) -> u64 {
        (capacity as u64 + stack as u64) * crate::frame::FRAME_LEN as u64 + capacity as u64 * 12
    }
}

/// The largest replay a run may ask for: 1,000,000 transitions, 4.8 GB, twenty times the paper's
/// 50,000. A bound checked before anything is allocated, so that a request for more than the
/// machine holds is refused as a bad field instead of aborting the process that serves it.
pub const MAX_REPLAY_CAPACITY: usize = 1_000_000;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_that_would_overflow_or_exhaust_memory_are_refused_by_field() {
        let huge = FusionConfig {
            band_columns: [usize::MAX, 1, 80],
            ..FusionConfig::default()
        };
        assert_eq!(huge.validate().unwrap_err().field, "band_columns");
        let wrapping = FusionConfig {
            band_columns: [usize::MAX - 1, 2, 80],
            ..FusionConfig::default()
        };
        assert_eq!(wrapping.validate().unwrap_err().field, "band_columns");
        let memory = |replay_capacity| MemoryConfig {
            stack_frames: 16,
            replay_capacity,
        };
        assert!(memory(MAX_REPLAY_CAPACITY).validate().is_ok());
        for capacity in [MAX_REPLAY_CAPACITY + 1, 1_000_000_000_000, usize::MAX] {
            let e = memory(capacity).validate().unwrap_err();
            assert_eq!(e.field, "replay_capacity", "{capacity}");
            assert!(e.message.contains("at most"), "{}", e.message);
        }
        assert_eq!(
            MemoryConfig::default().replay_bytes(),
            (50_008 * 4800 + 50_000 * 12) as u64
        );
    }

    #[test]
    fn defaults_are_the_papers_values() {
        assert_eq!(RobotConfig::default().radius_m, 0.177);
        assert_eq!(RangeSensorConfig::default().angles_deg, [30.0, 0.0, -30.0]);
        assert_eq!(FusionConfig::default().band_columns, [27, 26, 27]);
        assert_eq!(MemoryConfig::default().stack_frames, 8);
        assert_eq!(MemoryConfig::default().replay_capacity, 50_000);
        assert_eq!(RewardConfig::default().motion_weight, 1.0);
        for result in [
            RobotConfig::default().validate(),
            CameraConfig::default().validate(),
            RangeSensorConfig::default().validate(),
            FusionConfig::default().validate(),
            RewardConfig::default().validate(),
            ActionConfig::default().validate(),
            MemoryConfig::default().validate(),
        ] {
            assert_eq!(result, Ok(()));
        }
    }

    #[test]
    fn bad_values_name_their_field() {
        let memory = MemoryConfig {
            stack_frames: 17,
            ..MemoryConfig::default()
        };
        assert_eq!(memory.validate().unwrap_err().field, "stack_frames");
        let memory = MemoryConfig {
            stack_frames: 0,
            ..MemoryConfig::default()
        };
        assert_eq!(
            memory.validate().unwrap_err().within("memory").field,
            "memory.stack_frames"
        );
        let fusion = FusionConfig {
            band_columns: [27, 27, 27],
            ..FusionConfig::default()
        };
        assert_eq!(fusion.validate().unwrap_err().field, "band_columns");
        // The three bands share a quarter of the image: 8 + 4 + 3 rows fit, 8 + 4 + 4 do not.
        let bands = |planner_rows| FusionConfig {
            visit_rows: 8,
            frontier_rows: 4,
            planner_rows,
            ..FusionConfig::default()
        };
        assert!(bands(3).validate().is_ok());
        assert_eq!(bands(4).validate().unwrap_err().field, "planner_rows");
        assert_eq!(
            bands(usize::MAX).validate().unwrap_err().field,
            "planner_rows"
        );
        assert_eq!(bands(3).overlay_rows(), MAX_VISIT_ROWS);
        let camera = CameraConfig {
            min_range_m: 6.0,
            ..CameraConfig::default()
        };
        assert_eq!(camera.validate().unwrap_err().field, "max_range_m");
        let robot = RobotConfig {
            radius_m: f32::NAN,
            ..RobotConfig::default()
        };
        assert_eq!(robot.validate().unwrap_err().field, "radius_m");
        let reward = RewardConfig {
            motion_weight: -0.5,
            ..RewardConfig::default()
        };
        assert_eq!(reward.validate().unwrap_err().field, "motion_weight");
        let reward = RewardConfig {
            planner_heading: f32::INFINITY,
            ..RewardConfig::default()
        };
        assert_eq!(reward.validate().unwrap_err().field, "planner_heading");
    }

    #[test]
    fn json_fills_missing_fields_and_refuses_unknown_ones() {
        let memory: MemoryConfig = serde_json::from_str(r#"{"stack_frames": 5}"#).unwrap();
        assert_eq!(
            memory,
            MemoryConfig {
                stack_frames: 5,
                replay_capacity: 50_000
            }
        );
        let err = serde_json::from_str::<MemoryConfig>(r#"{"stack_frame": 5}"#).unwrap_err();
        assert!(err.to_string().contains("stack_frame"), "{err}");
    }
}
