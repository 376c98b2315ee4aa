//! The runner: training runs on dedicated OS threads (never on the async workers), a queue
//! with a fixed number of concurrent runs, and the in-memory view of every run that the routes
//! answer from. Each state change is written to the run's `status.json` before it is
//! announced, so what a client sees is what a restart would find.

use std::collections::{BTreeMap, HashMap, VecDeque};
use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::{Arc, Mutex, RwLock};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use mdrl_learn::{Job, JobError, MetricRecord, RunConfig};
use mdrl_sim::{SimBody, SimConfig};
use serde::Serialize;
use tokio::sync::broadcast;

use crate::error::ApiError;
use crate::events::{Progress, RunEvent};
use crate::run_status::{RunStatus, StatusFile, unix_now};
use crate::run_store::{RunStore, StoredRun};

mod slurm;
pub use slurm::SlurmExecutor;

/// Events a slow follower may fall behind by before it is told it lagged.
const EVENT_BUFFER: usize = 64;

/// What a stop flag asks of a training thread.
const KEEP_GOING: u8 = 0;
const STOP_REQUESTED: u8 = 1;
const SHUTTING_DOWN: u8 = 2;

/// A run as the API shows it.
#[derive(Debug, Clone, Serialize, utoipa::ToSchema)]
pub struct RunSummary {
    /// The run's id.
    pub id: String,
    /// Its status.
    pub status: RunStatus,
    /// Steps taken.
    pub step: u64,
    /// Its step budget.
    pub steps: u64,
    /// Why it failed, if it did.
    pub error: Option<String>,
    /// When it was created (seconds since 1970, UTC).
    pub created_unix_s: u64,
    /// When its status last changed.
    pub updated_unix_s: u64,
    /// The last metrics window it recorded.
    pub last_metrics: Option<MetricRecord>,
    /// Its full run config.
    pub config: RunConfig,
}

struct RunEntry {
    summary: RunSummary,
    events: broadcast::Sender<RunEvent>,
}

struct Active {
    stop: Arc<AtomicU8>,
    thread: Option<JoinHandle<()>>,
}

#[derive(Default)]
struct Control {
    queue: VecDeque<String>,
    active: HashMap<String, Active>,
    shutting_down: bool,
}

struct Inner {
    store: RunStore,
    /// The runs as the API shows them. Held only for in-memory reads and updates, never across
    /// file I/O, so `list`, `get` and `subscribe` never wait behind a disk.
    runs: RwLock<BTreeMap<String, RunEntry>>,
    /// Held while a new run's id is picked and its directory made, so that two requests in the
    /// same second get different ids.
    creating: Mutex<()>,
    /// Held across a status change and the write of its status file, so that the files are
    /// written in the order of the changes.
    status_io: Mutex<()>,
    control: Mutex<Control>,
    max_concurrent: usize,
    progress_interval: Duration,
    /// Where runs train: `None` on threads here, or as Slurm jobs.
    slurm: Option<SlurmExecutor>,
}

/// The most runs that wait in the queue; one more is refused (429). A queued run holds no
/// memory yet, but each is a directory and a promise of hours of machine time: past this, a
/// client is looping, not planning.
pub const MAX_QUEUED_RUNS: usize = 64;

/// A 429 when the queue is full.
fn queue_has_room(control: &Control) -> Result<(), ApiError> {
    if control.queue.len() >= MAX_QUEUED_RUNS {
        return Err(ApiError::with_status(
            axum::http::StatusCode::TOO_MANY_REQUESTS,
            format!(
                "{} runs are queued, the most this server takes ({MAX_QUEUED_RUNS}); stop one or \
                 wait until one starts",
                control.queue.len()
            ),
        ));
    }
    Ok(())
}

/// Training runs and their queue. Cheap to clone; all clones share one runner.
#[derive(Clone)]
pub struct Runner {
    inner: Arc<Inner>,
}

impl Runner {
    /// A runner over `store`, with the runs read back from disk (those cut off by a crash are
    /// marked interrupted), running at most `max_concurrent` runs at once and sending progress
    /// at most once per `progress_interval`.
    pub fn new(
        store: RunStore,
        max_concurrent: usize,
        progress_interval: Duration,
    ) -> std::io::Result<Self> {
        Self::with_executor(store, max_concurrent, progress_interval, None)
    }

    /// As [`Runner::new`], with runs submitted to Slurm when `slurm` is given: then a run whose
    /// job Slurm still holds stays queued or running and is followed again, and `max_concurrent`
    /// is Slurm's business.
    pub fn with_executor(
        store: RunStore,
        max_concurrent: usize,
        progress_interval: Duration,
        slurm: Option<SlurmExecutor>,
    ) -> std::io::Result<Self> {
        let mut runs = BTreeMap::new();
        let mut followed = Vec::new();
        let on_slurm = slurm.is_some();
        let recovered =
            store.recover_except(|run| on_slurm && slurm::has_live_job(&store.dir(&run.id)))?;
        for stored in recovered {
            if stored.status.status.is_active() {
                followed.push(stored.id.clone());
            }
            let metrics = mdrl_learn::run_dir::RunDir::existing(&store.dir(&stored.id))
                .and_then(|dir| dir.read_metrics())
                .unwrap_or_default();
            let mut entry = entry_from(stored, metrics.last().cloned());
            // A run cut off by a crash last wrote its status when it started (step 0).
            entry.summary.step = checkpoint_step(&store, &entry.summary.id, entry.summary.step);
            runs.insert(entry.summary.id.clone(), entry);
        }
        let runner = Self {
            inner: Arc::new(Inner {
                store,
                runs: RwLock::new(runs),
                creating: Mutex::new(()),
                status_io: Mutex::new(()),
                control: Mutex::new(Control::default()),
                max_concurrent: max_concurrent.max(1),
                progress_interval,
                slurm,
            }),
        };
        for id in followed {
            if let Some(job) = slurm::read_job(&runner.inner.store.dir(&id)) {
                Inner::follow(&runner.inner, &id, job.job);
            }
        }
        Ok(runner)
    }

    /// The store the runs live in.
    pub fn store(&self) -> &RunStore {
        &self.inner.store
    }

    /// Every run, oldest id first.
    pub fn list(&self) -> Vec<RunSummary> {
        let runs = self.inner.runs.read().expect("runs lock");
        runs.values().map(|e| e.summary.clone()).collect()
    }

    /// One run.
    pub fn get(&self, id: &str) -> Result<RunSummary, ApiError> {
        let runs = self.inner.runs.read().expect("runs lock");
        runs.get(id)
            .map(|e| e.summary.clone())
            .ok_or_else(|| not_found(id))
    }

    /// The run's current state and a receiver of its later events, taken together so that no
    /// event falls between them.
    pub fn subscribe(
        &self,
        id: &str,
    ) -> Result<(RunSummary, broadcast::Receiver<RunEvent>), ApiError> {
        let runs = self.inner.runs.read().expect("runs lock");
        let entry = runs.get(id).ok_or_else(|| not_found(id))?;
        Ok((entry.summary.clone(), entry.events.subscribe()))
    }

    /// Creates a run of `config` (already validated, its world a shipped one) and queues it.
    /// Refused, with nothing written, when [`MAX_QUEUED_RUNS`] wait already.
    pub fn create(
        &self,
        config: RunConfig,
        world: &mdrl_sim::World,
    ) -> Result<RunSummary, ApiError> {
        {
            let control = self.control();
            if control.shutting_down {
                return Err(ApiError::shutting_down());
            }
            queue_has_room(&control)?;
        }
        let id = {
            // One creator at a time picks ids, so two requests in the same second differ.
            let _creating = self
                .inner
                .creating
                .lock()
                .unwrap_or_else(|e| e.into_inner());
            let id = self.inner.store.new_id(&config, world);
            let status = self
                .inner
                .store
                .create(&id, &config)
                .map_err(|e| ApiError::internal(format!("creating run {id}: {e}")))?;
            if let Some(executor) = &self.inner.slurm {
                // Refused, the run never was: its directory goes.
                if let Err(refused) = slurm::submit(executor, &id, &self.inner.store.dir(&id)) {
                    if let Ok(aside) = self.inner.store.set_aside(&id) {
                        let _ = std::fs::remove_dir_all(aside);
                    }
                    return Err(refused);
                }
            }
            let entry = entry_from(
                StoredRun {
                    id: id.clone(),
                    status,
                    config,
                },
                None,
            );
            self.inner
                .runs
                .write()
                .expect("runs lock")
                .insert(id.clone(), entry);
            id
        };
        tracing::info!("run {id} created");
        if self.inner.slurm.is_some() {
            Inner::follow_submitted(&self.inner, &id);
        } else {
            self.control().queue.push_back(id.clone());
            Inner::pump(&self.inner);
        }
        self.get(&id)
    }

    /// Asks a running run to stop (it checkpoints first, then reports `stopped`), or takes a
    /// queued one off the queue.
    pub fn stop(&self, id: &str) -> Result<RunSummary, ApiError> {
        let status = self.get(id)?.status;
        let mut control = self.control();
        if let Some(active) = control.active.get(id) {
            active.stop.store(STOP_REQUESTED, Ordering::SeqCst);
            drop(control);
            return self.get(id);
        }
        if let Some(at) = control.queue.iter().position(|q| q == id) {
            control.queue.remove(at);
            drop(control);
            self.inner.set_status(id, RunStatus::Stopped, None);
            return self.get(id);
        }
        Err(ApiError::conflict(format!(
            "run {id} is {}, not running or queued",
            status.as_str()
        )))
    }

    /// Queues a stopped, failed or interrupted run to continue from its last checkpoint.
    pub fn resume(&self, id: &str) -> Result<RunSummary, ApiError> {
        let status = self.get(id)?.status;
        if !status.can_resume() {
            return Err(ApiError::conflict(format!(
                "run {id} is {}; only stopped, failed or interrupted runs resume",
                status.as_str()
            )));
        }
        {
            let mut control = self.control();
            if control.shutting_down {
                return Err(ApiError::shutting_down());
            }
            if control.active.contains_key(id) || control.queue.iter().any(|q| q == id) {
                return Err(ApiError::conflict(format!("run {id} is already queued")));
            }
            if let Some(executor) = &self.inner.slurm {
                // Under the control lock, so two resumes cannot both submit.
                slurm::submit(executor, id, &self.inner.store.dir(id))?;
                drop(control);
                self.inner.set_status(id, RunStatus::Queued, None);
                Inner::follow_submitted(&self.inner, id);
                return self.get(id);
            }
            queue_has_room(&control)?;
            control.queue.push_back(id.to_string());
        }
        self.inner.set_status(id, RunStatus::Queued, None);
        Inner::pump(&self.inner);
        self.get(id)
    }

    /// Deletes a run that is neither running nor queued, with its directory.
    pub fn delete(&self, id: &str) -> Result<(), ApiError> {
        let aside = {
            let control = self.control();
            let mut runs = self.inner.runs.write().expect("runs lock");
            let entry = runs.get(id).ok_or_else(|| not_found(id))?;
            if entry.summary.status.is_active() || control.active.contains_key(id) {
                return Err(ApiError::conflict(format!(
                    "run {id} is {}; stop it before deleting it",
                    entry.summary.status.as_str()
                )));
            }
            // One rename, under the locks: from here the run is gone.
            let aside = self
                .inner
                .store
                .set_aside(id)
                .map_err(|e| ApiError::internal(format!("deleting run {id}: {e}")))?;
            runs.remove(id);
            aside
        };
        // Its files go after the locks are let go: removing a run's checkpoints takes a while.
        if let Err(e) = std::fs::remove_dir_all(&aside) {
            tracing::warn!("removing {} of deleted run {id}: {e}", aside.display());
        }
        tracing::info!("run {id} deleted");
        Ok(())
    }

    /// Starts the shutdown: no new runs, queued runs become interrupted, running runs are
    /// asked to checkpoint and end as interrupted. [`Runner::join`] waits for them.
    pub fn begin_shutdown(&self) {
        let queued: Vec<String> = {
            let mut control = self.control();
            control.shutting_down = true;
            for active in control.active.values() {
                active.stop.store(SHUTTING_DOWN, Ordering::SeqCst);
            }
            control.queue.drain(..).collect()
        };
        for id in queued {
            self.inner.set_status(&id, RunStatus::Interrupted, None);
        }
    }

    /// Waits for every training thread to end (after [`Runner::begin_shutdown`], each ends
    /// with a checkpoint).
    pub fn join(&self) {
        loop {
            let thread = {
                let mut control = self.control();
                control
                    .active
                    .values_mut()
                    .find_map(|active| active.thread.take())
            };
            match thread {
                Some(thread) => {
                    let _ = thread.join();
                }
                None => break,
            }
        }
    }

    /// Whether any run is training now.
    pub fn any_running(&self) -> bool {
        !self.control().active.is_empty()
    }

    fn control(&self) -> std::sync::MutexGuard<'_, Control> {
        self.inner.control.lock().expect("control lock")
    }
}

fn not_found(id: &str) -> ApiError {
    ApiError::not_found("id", format!("no run with id \"{id}\""))
}

fn entry_from(stored: StoredRun, last_metrics: Option<MetricRecord>) -> RunEntry {
    let (events, _) = broadcast::channel(EVENT_BUFFER);
    RunEntry {
        summary: RunSummary {
            id: stored.id,
            status: stored.status.status,
            step: stored.status.step,
            steps: stored.config.steps,
            error: stored.status.error,
            created_unix_s: stored.status.created_unix_s,
            updated_unix_s: stored.status.updated_unix_s,
            last_metrics,
            config: stored.config,
        },
        events,
    }
}

/// How a training thread ended without an error.
enum Ended {
    Finished,
    Stopped,
    ShutDown,
}

impl Inner {
    /// Follows run `id`'s job just submitted (its id in `slurm-job.json`).
    fn follow_submitted(inner: &Arc<Inner>, id: &str) {
        match slurm::read_job(&inner.store.dir(id)) {
            Some(record) => Inner::follow(inner, id, record.job),
            None => inner.set_status(
                id,
                RunStatus::Failed,
                Some("its Slurm job id was not recorded".into()),
            ),
        }
    }

    /// Starts a watcher thread over run `id`'s Slurm job `job`; it holds the run's slot in
    /// `active` as a training thread does, so stop, delete and shutdown treat both alike.
    fn follow(inner: &Arc<Inner>, id: &str, job: String) {
        let stop = Arc::new(AtomicU8::new(KEEP_GOING));
        let mut control = inner.control.lock().expect("control lock");
        let thread = {
            let (inner, id, stop) = (inner.clone(), id.to_string(), stop.clone());
            std::thread::Builder::new()
                .name(format!("slurm {id}"))
                .spawn(move || slurm::watch(inner, id, job, stop))
        };
        match thread {
            Ok(thread) => {
                control.active.insert(
                    id.to_string(),
                    Active {
                        stop,
                        thread: Some(thread),
                    },
                );
            }
            Err(e) => {
                drop(control);
                tracing::error!("cannot start a watcher for run {id}: {e}");
                inner.set_status(id, RunStatus::Failed, Some(format!("no thread: {e}")));
            }
        }
    }

    /// The run's step as the API shows it.
    fn get_step(&self, id: &str) -> u64 {
        let runs = self.runs.read().expect("runs lock");
        runs.get(id).map_or(0, |e| e.summary.step)
    }

    /// The run's status as the API shows it.
    fn get_status(&self, id: &str) -> Option<RunStatus> {
        let runs = self.runs.read().expect("runs lock");
        runs.get(id).map(|e| e.summary.status)
    }

    /// The run's step budget.
    fn get_steps(&self, id: &str) -> u64 {
        let runs = self.runs.read().expect("runs lock");
        runs.get(id).map_or(0, |e| e.summary.steps)
    }

    /// Starts queued runs while there are free slots.
    fn pump(inner: &Arc<Inner>) {
        let mut control = inner.control.lock().expect("control lock");
        while !control.shutting_down && control.active.len() < inner.max_concurrent {
            let Some(id) = control.queue.pop_front() else {
                break;
            };
            let stop = Arc::new(AtomicU8::new(KEEP_GOING));
            let thread = {
                let (inner, id, stop) = (inner.clone(), id.clone(), stop.clone());
                std::thread::Builder::new()
                    .name(format!("run {id}"))
                    .spawn(move || run_thread(inner, id, stop))
            };
            match thread {
                Ok(thread) => {
                    control.active.insert(
                        id,
                        Active {
                            stop,
                            thread: Some(thread),
                        },
                    );
                }
                Err(e) => {
                    drop(control);
                    tracing::error!("cannot start a thread for run {id}: {e}");
                    inner.set_status(&id, RunStatus::Failed, Some(format!("no thread: {e}")));
                    control = inner.control.lock().expect("control lock");
                }
            }
        }
    }

    /// Writes and announces a status change.
    fn set_status(&self, id: &str, status: RunStatus, error: Option<String>) {
        let _in_order = self.status_io.lock().unwrap_or_else(|e| e.into_inner());
        let (file, events) = {
            let mut runs = self.runs.write().expect("runs lock");
            let Some(entry) = runs.get_mut(id) else {
                return;
            };
            let summary = &mut entry.summary;
            summary.status = status;
            summary.error = error.clone();
            summary.updated_unix_s = unix_now();
            let file = StatusFile {
                status,
                step: summary.step,
                error: error.clone(),
                created_unix_s: summary.created_unix_s,
                updated_unix_s: summary.updated_unix_s,
            };
            (file, entry.events.clone())
        };
        // The file (with its fsync) outside the runs lock; `status_io` keeps the order.
        if let Err(e) = self.store.write_status(id, &file) {
            tracing::error!("writing the status of run {id}: {e}");
        }
        tracing::info!("run {id}: {} at step {}", status.as_str(), file.step);
        let _ = events.send(RunEvent::Status {
            status,
            step: file.step,
            error,
        });
    }

    fn update(&self, id: &str, step: u64, record: Option<MetricRecord>) {
        let mut runs = self.runs.write().expect("runs lock");
        if let Some(entry) = runs.get_mut(id) {
            entry.summary.step = step;
            if record.is_some() {
                entry.summary.last_metrics = record;
            }
        }
    }

    fn publish(&self, id: &str, progress: Progress) {
        let runs = self.runs.read().expect("runs lock");
        if let Some(entry) = runs.get(id) {
            let _ = entry.events.send(RunEvent::Progress(progress));
        }
    }
}

/// `message` with the run directory's path taken out of it, so that a file is named as the
/// run knows it (`config.json`), not by where the server keeps it.
fn without_dir(message: &str, dir: &std::path::Path) -> String {
    let dir = dir.display().to_string();
    message
        .replace(&format!("{dir}/"), "")
        .replace(&dir, "the run's directory")
}

/// The step a stopped or interrupted run continues from: that of its last checkpoint, which the
/// weights written beside it record, or the status file's if there are none.
fn checkpoint_step(store: &RunStore, id: &str, status_step: u64) -> u64 {
    std::fs::read(store.weights(id))
        .ok()
        .and_then(|bytes| mdrl_learn::Policy::read_header(&bytes).ok())
        .map_or(status_step, |header| header.trained_steps.max(status_step))
}

/// The longest pause between two tries of a failed write.
const WRITE_RETRY_MAX: Duration = Duration::from_secs(30);

/// Retries the job's unwritten records and save, waiting longer each time (from 0.1 s up to
/// [`WRITE_RETRY_MAX`]), until they are written: `Ok`. A stop or shutdown asked meanwhile ends
/// the wait with the run's end, after one last try to save (which fails the run if it cannot).
fn wait_for_writes<B: mdrl_core::Body>(
    job: &mut Job<B>,
    stop: &AtomicU8,
) -> Result<(), Result<(Ended, u64), JobError>> {
    let mut pause = Duration::from_millis(100);
    loop {
        let ended = match stop.load(Ordering::SeqCst) {
            STOP_REQUESTED => Some(Ended::Stopped),
            SHUTTING_DOWN => Some(Ended::ShutDown),
            _ => None,
        };
        if let Some(ended) = ended {
            let saved = job.flush().and_then(|()| job.save());
            return Err(saved.map(|()| (ended, job.steps())));
        }
        std::thread::sleep(pause);
        if job.flush().is_ok() {
            return Ok(());
        }
        pause = (pause * 2).min(WRITE_RETRY_MAX);
    }
}

/// The body of a training thread: train, then record how it ended and free the slot.
fn run_thread(inner: Arc<Inner>, id: String, stop: Arc<AtomicU8>) {
    let outcome =
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| train(&inner, &id, &stop)));
    let (status, error) = match outcome {
        Ok(Ok((ended, step))) => {
            // The status carries the step the checkpoint holds, the one a resume starts at.
            inner.update(&id, step, None);
            match ended {
                Ended::Finished => (RunStatus::Finished, None),
                Ended::Stopped => (RunStatus::Stopped, None),
                Ended::ShutDown => (RunStatus::Interrupted, None),
            }
        }
        Ok(Err(e)) => {
            tracing::error!("run {id} failed: {e}");
            // The API shows the error: files by their name in the run, not the server's path.
            let dir = inner.store.dir(&id);
            (RunStatus::Failed, Some(without_dir(&e.to_string(), &dir)))
        }
        Err(_) => {
            tracing::error!("run {id}: its training thread panicked");
            (
                RunStatus::Failed,
                Some("the training thread panicked".into()),
            )
        }
    };
    {
        // Freed and announced under one lock: whoever sees the new status can act on it.
        let mut control = inner.control.lock().expect("control lock");
        control.active.remove(&id);
        inner.set_status(&id, status, error);
    }
    Inner::pump(&inner);
}

/// The paper's loop for one run (through [`Job`], which keeps metrics and checkpoints on
/// disk), watching the stop flag between steps.
fn train(inner: &Inner, id: &str, stop: &AtomicU8) -> Result<(Ended, u64), JobError> {
    let dir = inner.store.dir(id);
    let make_body = |config: &RunConfig| {
        let world = mdrl_sim::shipped::world(&config.world)
            .ok_or_else(|| {
                JobError::Config(mdrl_core::ConfigError::new("world", "not a shipped world"))
            })?
            .map_err(|e| JobError::Config(mdrl_core::ConfigError::new("world", e.to_string())))?;
        SimBody::new(world, SimConfig::default(), config.seed)
            .map_err(|e| JobError::Config(mdrl_core::ConfigError::new("world", e.to_string())))
    };
    let mut job = Job::resume(&dir, make_body)?;
    inner.update(id, job.steps(), None);
    inner.set_status(id, RunStatus::Running, None);
    let started = Instant::now();
    let first_step = job.steps();
    let mut last_sent: Option<Instant> = None;
    let mut last_record: Option<MetricRecord> = None;
    while !job.is_finished() {
        match stop.load(Ordering::SeqCst) {
            STOP_REQUESTED => {
                job.save()?;
                return Ok((Ended::Stopped, job.steps()));
            }
            SHUTTING_DOWN => {
                job.save()?;
                return Ok((Ended::ShutDown, job.steps()));
            }
            _ => {}
        }
        let report = match job.step(started.elapsed().as_secs_f64()) {
            Ok(report) => report,
            Err(JobError::Io { doing, error }) => {
                // A write failed (a full disk, no descriptors left): the job kept what it could
                // not write; pause until it can, instead of failing a run that can go on.
                tracing::warn!("run {id}: {doing}: {error}; pausing until it can be written");
                match wait_for_writes(&mut job, stop) {
                    Ok(()) => {
                        tracing::info!("run {id}: written; going on");
                        continue;
                    }
                    Err(stopping) => return stopping,
                }
            }
            Err(e) => return Err(e),
        };
        if report.record.is_some() {
            last_record = report.record.clone();
            inner.update(id, job.steps(), report.record);
        }
        let due = last_sent.is_none_or(|t| t.elapsed() >= inner.progress_interval);
        if due || job.is_finished() {
            let elapsed = started.elapsed().as_secs_f64().max(1e-9);
            let sps = (job.steps() - first_step) as f64 / elapsed;
            let steps = job.trainer().config().steps;
            inner.update(id, job.steps(), None);
            inner.publish(
                id,
                Progress {
                    step: job.steps(),
                    steps,
                    sps,
                    eta_s: if sps > 0.0 {
                        (steps - job.steps()) as f64 / sps
                    } else {
                        0.0
                    },
                    metrics: last_record.clone(),
                    exploration: job.trainer().exploration(),
                },
            );
            last_sent = Some(Instant::now());
        }
    }
    Ok((Ended::Finished, job.steps()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_name_files_as_the_run_knows_them() {
        let dir = std::path::Path::new("/srv/mdrl/data/runs/simple__dqn__n8__1__x");
        assert_eq!(
            without_dir(
                "reading /srv/mdrl/data/runs/simple__dqn__n8__1__x/config.json: No such file",
                dir
            ),
            "reading config.json: No such file"
        );
        assert_eq!(
            without_dir("cannot open /srv/mdrl/data/runs/simple__dqn__n8__1__x", dir),
            "cannot open the run's directory"
        );
        assert_eq!(without_dir("no path here", dir), "no path here");
    }
}
