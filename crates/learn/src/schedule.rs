//! Exploration schedules as small pure functions (CleanRL's `linear_schedule`).

/// Linear interpolation from `start` to `end` over `duration` steps, then `end`.
pub fn linear_schedule(start: f32, end: f32, duration: u64, step: u64) -> f32 {
    if duration == 0 || step >= duration {
        return end;
    }
    start + (end - start) * (step as f32 / duration as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn anneals_then_holds() {
        assert_eq!(linear_schedule(1.0, 0.1, 50_000, 0), 1.0);
        assert!((linear_schedule(1.0, 0.1, 50_000, 25_000) - 0.55).abs() < 1e-6);
        assert_eq!(linear_schedule(1.0, 0.1, 50_000, 50_000), 0.1);
        assert_eq!(linear_schedule(1.0, 0.1, 50_000, 90_000), 0.1);
        assert_eq!(linear_schedule(1.0, 0.1, 0, 0), 0.1);
    }
}
