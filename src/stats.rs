//! The statistics of `mdrl report`, after Agarwal et al. 2021, "Deep reinforcement learning at
//! the edge of the statistical precipice" (the `rliable` library): the interquartile mean,
//! percentile bootstrap intervals, the stratified bootstrap over runs, and the probability of
//! improvement. Every resampling draws from a seeded [`Rng`], so a report is the same each time
//! it is drawn from the same run files.
//!
//! A score matrix is `scores[run][task]`: one row per training run (a training seed, or a
//! baseline's replica), one column per task (an evaluation seed in one world at one ε). The
//! stratified bootstrap resamples the runs of each task independently, as rliable's
//! `StratifiedBootstrap` does, so every resample keeps every task.

use mdrl_core::Rng;

/// Resamples per interval (a fixed choice, not tuned: no comparison with other counts was run).
pub const BOOTSTRAP_RESAMPLES: usize = 10_000;

/// The RNG stream of the report's resampling (any fixed seed would do; this one is written down
/// so that a report can be redrawn exactly).
pub const REPORT_SEED: u64 = 20_211_207;

/// The resampling RNG of one statistic, named by `key` (its table, row and column): each has a
/// stream of its own, so that a run added to one config, or a window added to a curve, moves no
/// other interval in the report.
pub fn rng_for(key: &str) -> Rng {
    // FNV-1a: a fixed, portable hash of the key.
    let stream = key.bytes().fold(0xCBF2_9CE4_8422_2325u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01B3)
    });
    Rng::for_stream(REPORT_SEED, stream)
}

/// A point estimate with its 95 % interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// The statistic on the data as observed.
    pub value: f64,
    /// 2.5th percentile of the bootstrap distribution.
    pub low: f64,
    /// 97.5th percentile of the bootstrap distribution.
    pub high: f64,
}

/// The arithmetic mean; NaN for no values.
pub fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len() as f64
}

/// The interquartile mean: the mean of the values left after a quarter (rounded down) of them is
/// cut from each end, as `scipy.stats.trim_mean(values, 0.25)` and rliable's `aggregate_iqm`
/// compute it. It is robust to a few outlying runs, unlike the mean, and uses half of the data,
/// unlike the median.
pub fn iqm(values: &[f64]) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let cut = sorted.len() / 4;
    mean(&sorted[cut..sorted.len() - cut])
}

/// The value at quantile `q` (0 to 1) of sorted values, interpolated linearly between the two
/// nearest ranks (numpy's default `percentile` method).
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    let position = q * (sorted.len() - 1) as f64;
    let below = position.floor() as usize;
    let above = position.ceil() as usize;
    let weight = position - below as f64;
    sorted[below] * (1.0 - weight) + sorted[above] * weight
}

/// The 95 % percentile interval of a bootstrap distribution.
fn percentile_interval(value: f64, mut resampled: Vec<f64>) -> Estimate {
    resampled.sort_by(f64::total_cmp);
    Estimate {
        value,
        low: quantile(&resampled, 0.025),
        high: quantile(&resampled, 0.975),
    }
}

/// `statistic` of `values` with a plain percentile bootstrap interval: each resample draws as
/// many values as there are, with replacement. For the learning curves, where `values` are the
/// training seeds' values at one window.
pub fn bootstrap(values: &[f64], statistic: fn(&[f64]) -> f64, rng: &mut Rng) -> Estimate {
    let mut sample = vec![0.0; values.len()];
    let resampled = (0..BOOTSTRAP_RESAMPLES)
        .map(|_| {
            for slot in &mut sample {
                *slot = values[rng.below(values.len() as u32) as usize];
            }
            statistic(&sample)
        })
        .collect();
    percentile_interval(statistic(values), resampled)
}

/// The runs of each task resampled with replacement, independently per task: row `i` of the
/// result holds, for every task, the score of the run drawn for that task in slot `i`.
fn stratified_resample(scores: &[Vec<f64>], rng: &mut Rng, out: &mut [Vec<f64>]) {
    let runs = scores.len() as u32;
    for task in 0..scores[0].len() {
        for row in out.iter_mut() {
            row[task] = scores[rng.below(runs) as usize][task];
        }
    }
}

/// The IQM over every score of a runs × tasks matrix, with a stratified bootstrap interval.
pub fn iqm_stratified(scores: &[Vec<f64>], rng: &mut Rng) -> Estimate {
    let flat = |matrix: &[Vec<f64>]| matrix.iter().flatten().copied().collect::<Vec<f64>>();
    let mut sample = scores.to_vec();
    let resampled = (0..BOOTSTRAP_RESAMPLES)
        .map(|_| {
            stratified_resample(scores, rng, &mut sample);
            iqm(&flat(&sample))
        })
        .collect();
    percentile_interval(iqm(&flat(scores)), resampled)
}

/// P(X > Y) for one task: the share of run pairs in which X scores higher, ties counted half
/// (the Mann-Whitney U statistic over m × n).
fn pairwise_improvement(x: &[f64], y: &[f64]) -> f64 {
    let wins: f64 = x
        .iter()
        .flat_map(|a| {
            y.iter().map(move |b| match a.partial_cmp(b) {
                Some(std::cmp::Ordering::Greater) => 1.0,
                Some(std::cmp::Ordering::Equal) => 0.5,
                _ => 0.0,
            })
        })
        .sum();
    wins / (x.len() * y.len()) as f64
}

/// The average over tasks of P(X > Y) for one task.
fn improvement_over_tasks(x: &[Vec<f64>], y: &[Vec<f64>]) -> f64 {
    let tasks = x[0].len();
    let column = |m: &[Vec<f64>], t: usize| m.iter().map(|row| row[t]).collect::<Vec<f64>>();
    (0..tasks)
        .map(|t| pairwise_improvement(&column(x, t), &column(y, t)))
        .sum::<f64>()
        / tasks as f64
}

/// The probability of improvement of X over Y (rliable's `probability_of_improvement`): the
/// chance that a run of X scores higher than a run of Y on a task, averaged over tasks, with a
/// stratified bootstrap interval that resamples the runs of X and of Y independently. Both
/// matrices must have the same tasks (columns).
pub fn probability_of_improvement(x: &[Vec<f64>], y: &[Vec<f64>], rng: &mut Rng) -> Estimate {
    let (mut x_sample, mut y_sample) = (x.to_vec(), y.to_vec());
    let resampled = (0..BOOTSTRAP_RESAMPLES)
        .map(|_| {
            stratified_resample(x, rng, &mut x_sample);
            stratified_resample(y, rng, &mut y_sample);
            improvement_over_tasks(&x_sample, &y_sample)
        })
        .collect();
    percentile_interval(improvement_over_tasks(x, y), resampled)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iqm_cuts_a_quarter_from_each_end_rounded_down() {
        // 8 values, sorted -50, 1, 2, 3, 4, 5, 6, 100: 2 cut from each end, the mean of 2 to 5.
        assert_eq!(iqm(&[100.0, 1.0, 5.0, 3.0, 4.0, 6.0, 2.0, -50.0]), 3.5);
        // 5 values: 1 cut from each end, the mean of 2, 3, 4 (scipy's trim_mean gives 3.0).
        assert_eq!(iqm(&[5.0, 4.0, 3.0, 2.0, 1.0]), 3.0);
        // 3 values: nothing cut, so the plain mean.
        assert_eq!(iqm(&[1.0, 2.0, 6.0]), 3.0);
        // 25 values (5 runs × 5 tasks): 6 cut from each end, the mean of 7..=19.
        let values: Vec<f64> = (1..=25).map(f64::from).collect();
        assert_eq!(iqm(&values), 13.0);
    }

    #[test]
    fn quantiles_interpolate_between_ranks_as_numpy_does() {
        let sorted = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(quantile(&sorted, 0.0), 1.0);
        assert_eq!(quantile(&sorted, 0.5), 3.0);
        assert_eq!(quantile(&sorted, 0.1), 1.4, "0.1 × 4 = rank 0.4");
        assert_eq!(quantile(&sorted, 0.975), 4.9);
    }

    #[test]
    fn improvement_counts_wins_and_half_ties_averaged_over_tasks() {
        // Task 0: x = {3, 1}, y = {2, 2}: (3 > 2) twice, (1 > 2) never, so 2 / 4 = 0.5.
        // Task 1: x = {5, 5}, y = {5, 4}: ties count half: (0.5 + 1 + 0.5 + 1) / 4 = 0.75.
        let x = vec![vec![3.0, 5.0], vec![1.0, 5.0]];
        let y = vec![vec![2.0, 5.0], vec![2.0, 4.0]];
        assert_eq!(improvement_over_tasks(&x, &y), 0.625);
        let mut rng = Rng::new(1);
        let estimate = probability_of_improvement(&x, &y, &mut rng);
        assert_eq!(estimate.value, 0.625);
        assert!(
            estimate.low <= 0.625 && 0.625 <= estimate.high,
            "{estimate:?}"
        );
        // Every resample of task 1 lies in [0.5, 1] and of task 0 in [0, 1]: so the average
        // stays within [0.25, 1].
        assert!(estimate.low >= 0.25 && estimate.high <= 1.0, "{estimate:?}");
        // Against itself, one run per task, the probability is exactly one half.
        let single = vec![vec![1.0, 2.0]];
        let same = probability_of_improvement(&single, &single, &mut rng);
        assert_eq!((same.value, same.low, same.high), (0.5, 0.5, 0.5));
    }

    #[test]
    fn bootstrap_intervals_hold_the_estimate_and_collapse_for_constant_data() {
        let mut rng = Rng::new(7);
        let constant = bootstrap(&[2.0; 5], mean, &mut rng);
        assert_eq!(
            (constant.value, constant.low, constant.high),
            (2.0, 2.0, 2.0)
        );
        // The mean of {0, 10} resampled: 0, 5 or 10 with chances 1/4, 1/2, 1/4, so the 2.5th
        // and 97.5th percentiles are 0 and 10.
        let pair = bootstrap(&[0.0, 10.0], mean, &mut rng);
        assert_eq!((pair.value, pair.low, pair.high), (5.0, 0.0, 10.0));
        // A stratified resample keeps each task's values within that task's own runs.
        let scores = vec![vec![1.0, 100.0], vec![3.0, 300.0]];
        let estimate = iqm_stratified(&scores, &mut rng);
        assert_eq!(
            estimate.value, 51.5,
            "the IQM of 1, 3, 100, 300 is (3 + 100) / 2"
        );
        // The smallest possible resample is {1, 1, 100, 100} (IQM 50.5) and the largest
        // {3, 3, 300, 300} (IQM 151.5).
        assert!(
            estimate.low >= 50.5 && estimate.high <= 151.5,
            "{estimate:?}"
        );
        assert!(estimate.low < estimate.value && estimate.value < estimate.high);
    }

    #[test]
    fn the_same_seed_gives_the_same_interval() {
        let scores = vec![
            vec![1.0, 4.0, 2.0],
            vec![3.0, 1.0, 5.0],
            vec![2.0, 2.0, 9.0],
        ];
        let a = iqm_stratified(&scores, &mut Rng::new(REPORT_SEED));
        let b = iqm_stratified(&scores, &mut Rng::new(REPORT_SEED));
        assert_eq!(a, b);
    }
}
