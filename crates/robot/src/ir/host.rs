//! The host's side of the Arduino link in one value, for a control loop: bytes from the port go
//! in, the latest filtered ranges come out (paper section 4.1: Sharp curve, then a Kalman
//! filter per sensor).

use std::time::Duration;

use super::kalman::IrRangeFilter;
use super::protocol::{IrError, IrLineParser, IrStats};
use super::sharp::IrRange;

/// What one [`IrHost::receive`] call found.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct IrReceived {
    /// Lines accepted.
    pub lines: usize,
    /// Lines lost according to the sequence numbers.
    pub missed: u64,
    /// Lines dropped, with why.
    pub errors: Vec<IrError>,
}

/// The host's state of the IR link.
#[derive(Debug, Clone, Default)]
pub struct IrHost {
    parser: IrLineParser,
    filter: IrRangeFilter,
    latest: Option<[IrRange; 3]>,
    last_at: Option<Duration>,
}

impl IrHost {
    /// A link with `filter` (its curve and variances).
    pub fn new(filter: IrRangeFilter) -> Self {
        Self {
            filter,
            ..Self::default()
        }
    }

    /// Takes bytes read from the port at `now`; each accepted line updates the filters.
    pub fn receive(&mut self, now: Duration, bytes: &[u8]) -> IrReceived {
        let mut out = IrReceived::default();
        for result in self.parser.feed(bytes) {
            match result {
                Ok(reading) => {
                    self.latest = Some(self.filter.update(reading.counts));
                    self.last_at = Some(now);
                    out.lines += 1;
                    out.missed += reading.missed as u64;
                }
                Err(e) => out.errors.push(e),
            }
        }
        out
    }

    /// The latest filtered ranges, `[left, centre, right]`, once a line arrived.
    pub fn ranges(&self) -> Option<[IrRange; 3]> {
        self.latest
    }

    /// How long ago the last good line arrived (`None` before the first).
    pub fn age(&self, now: Duration) -> Option<Duration> {
        self.last_at.map(|at| now.saturating_sub(at))
    }

    /// Counts of the line parser.
    pub fn stats(&self) -> IrStats {
        self.parser.stats()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::protocol::{IrCounts, IrLine};
    use crate::ir::sharp::SharpCurve;

    #[test]
    fn lines_become_filtered_ranges_in_left_centre_right_order() {
        let curve = SharpCurve::default();
        let mut host = IrHost::default();
        assert_eq!(host.ranges(), None);
        let mut bytes = b"noise".to_vec();
        for seq in 0..10 {
            let counts = IrCounts {
                right: curve.metres_to_counts(0.2),
                centre: curve.metres_to_counts(0.5),
                left: 0,
            };
            bytes.extend(IrLine { seq, counts }.encode());
        }
        let got = host.receive(Duration::from_millis(40), &bytes);
        assert_eq!((got.lines, got.errors.len()), (10, 0));
        let [left, centre, right] = host.ranges().unwrap();
        assert_eq!(left, IrRange::TooFar);
        assert!((centre.metres().unwrap() - 0.5).abs() < 0.01);
        assert!((right.metres().unwrap() - 0.2).abs() < 0.005);
        assert_eq!(
            host.age(Duration::from_millis(100)),
            Some(Duration::from_millis(60))
        );
    }
}
