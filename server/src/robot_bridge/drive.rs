//! The drive thread: the control loop and the supervisor that keeps the bridge's state, takes
//! policy switches between steps and reports how the loop ended.

use super::*;

/// The server's view of the loop.
struct Bridge<'a> {
    inner: &'a Inner,
    interrupt: &'a AtomicBool,
    switches: mpsc::Receiver<Switch>,
    last_sent: Option<Instant>,
}

impl Bridge<'_> {
    fn observe(&mut self, job: &Job<KobukiBody>, report: Option<&StepReport>) {
        let body = job.trainer().body();
        let status = body.status();
        let (_, collisions) = body.counts();
        self.inner.update(|s| {
            s.step = job.steps();
            s.pose = Some(PoseView {
                x: status.pose.x,
                y: status.pose.y,
                yaw: status.pose.yaw,
            });
            s.ranges = status.ranges;
            if let Some(core) = status.core {
                s.bumpers = Some(BumpersView {
                    left: core.bumper_left(),
                    centre: core.bumper_centre(),
                    right: core.bumper_right(),
                });
                s.battery_v = Some(core.battery_volts());
                s.charger = Some(if core.charger.is_charged() {
                    "charged"
                } else if core.charger.is_charging() {
                    "charging"
                } else {
                    "discharging"
                });
            }
            s.speed_mm_s = status.sending.speed_mm_s;
            s.radius_mm = status.sending.radius_mm;
            s.hazard_stops = status.hazard_stops;
            s.collisions = collisions;
            if let Some(report) = report {
                s.collided = report.collided;
            }
        });
        if self
            .last_sent
            .is_none_or(|t| t.elapsed() >= self.inner.state_interval)
        {
            self.last_sent = Some(Instant::now());
            self.inner.publish_state();
        }
    }
}

impl Supervisor for Bridge<'_> {
    fn interrupted(&self) -> bool {
        self.interrupt.load(Ordering::SeqCst)
    }

    fn between_steps(&mut self, job: &mut Job<KobukiBody>) {
        while let Ok(switch) = self.switches.try_recv() {
            let loaded = job
                .trainer_mut()
                .agent_mut()
                .load_policy(&switch.policy)
                .map_err(|e| e.to_string());
            if loaded.is_ok() {
                let step = job.steps();
                self.inner
                    .update(|s| s.weights = Some(switch.weights.clone()));
                tracing::info!("robot: {} drives from step {step}", switch.weights);
                let _ = self.inner.events.send(RobotEvent::Policy {
                    weights: switch.weights.clone(),
                    step,
                });
            }
            let _ = switch.reply.send(loaded);
        }
    }

    fn stepped(&mut self, job: &Job<KobukiBody>, report: &StepReport) {
        self.observe(job, Some(report));
    }

    fn paused(&mut self, job: &Job<KobukiBody>, volts: f32) {
        tracing::info!("robot: battery low ({volts} V), paused for a charge");
        self.observe(job, None);
        self.inner.set_status(BridgeStatus::Paused, None);
    }

    fn waiting(&mut self, job: &Job<KobukiBody>) {
        self.observe(job, None);
    }

    fn resumed(&mut self, job: &Job<KobukiBody>, volts: f32, _charged: bool) {
        tracing::info!("robot: charged ({volts} V), driving on");
        self.observe(job, None);
        self.inner.set_status(BridgeStatus::Driving, None);
    }
}

/// The robot thread: drive until stopped or failed, then speed 0, checkpoint, let go.
pub(super) fn drive(
    inner: Arc<Inner>,
    mut control: ControlLoop,
    interrupt: Arc<AtomicBool>,
    switches: mpsc::Receiver<Switch>,
) {
    let mut bridge = Bridge {
        inner: &inner,
        interrupt: &interrupt,
        switches,
        last_sent: None,
    };
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        control.run(None, &mut bridge)
    }));
    drop(bridge);
    let finished = control.finish();
    let (status, error) = match outcome {
        Ok(Ok(_)) => (BridgeStatus::Stopped, None),
        Ok(Err(e)) => (BridgeStatus::Failed, Some(e)),
        Err(_) => (
            BridgeStatus::Failed,
            Some("the robot's control loop panicked".to_string()),
        ),
    };
    if let Err(e) = &finished.saved {
        tracing::error!("robot: saving the run's checkpoint: {e}");
    }
    match &error {
        Some(e) => tracing::error!("robot: stopped at step {}: {e}", finished.step),
        None => tracing::info!("robot: stopped at step {}", finished.step),
    }
    inner.update(|s| {
        s.connected = false;
        s.step = finished.step;
        s.speed_mm_s = 0;
        s.radius_mm = 0;
    });
    inner.set_status(status, error);
}
