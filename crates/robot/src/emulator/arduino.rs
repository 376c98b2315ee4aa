//! A device-side emulator of the IR sensors' Arduino: ranges from the simulator become ADC
//! counts through the inverse Sharp curve and then protocol lines, as the sketch in
//! `firmware/ir_sensors` writes them. Pure: the caller decides when a line is due (every
//! 20 ms for the real sketch) and where the bytes go.

use crate::ir::protocol::{IrCounts, IrLine};
use crate::ir::sharp::SharpCurve;

/// The emulated Arduino with its three sensors.
#[derive(Debug, Clone, PartialEq)]
pub struct ArduinoEmulator {
    curve: SharpCurve,
    seq: u16,
}

impl Default for ArduinoEmulator {
    fn default() -> Self {
        Self::new(SharpCurve::default())
    }
}

impl ArduinoEmulator {
    /// An Arduino whose sensors follow `curve`; its first line has sequence number 0, as after
    /// a reset.
    pub fn new(curve: SharpCurve) -> Self {
        Self { curve, seq: 0 }
    }

    /// The counts the sensors would read for obstacles at `ranges_m` = `[left, centre,
    /// right]` metres (the order of `RawSensors::ranges`); infinity for nothing in front.
    pub fn counts(&self, ranges_m: [f32; 3]) -> IrCounts {
        IrCounts::from_left_centre_right(ranges_m.map(|m| self.curve.metres_to_counts(m)))
    }

    /// The next line for `ranges_m` (`[left, centre, right]` metres), `\n` included.
    pub fn line(&mut self, ranges_m: [f32; 3]) -> Vec<u8> {
        self.line_from_counts(self.counts(ranges_m))
    }

    /// The next line for raw `counts` (a test's exact values).
    pub fn line_from_counts(&mut self, counts: IrCounts) -> Vec<u8> {
        let line = IrLine {
            seq: self.seq,
            counts,
        };
        self.seq = self.seq.wrapping_add(1);
        line.encode()
    }

    /// Skips `n` sequence numbers, as if `n` lines were lost on the link.
    pub fn drop_lines(&mut self, n: u16) {
        self.seq = self.seq.wrapping_add(n);
    }

    /// Restarts the sketch: the next line has sequence number 0.
    pub fn reset(&mut self) {
        self.seq = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::kalman::IrRangeFilter;
    use crate::ir::protocol::{IrError, IrLineParser};
    use crate::ir::sharp::IrRange;

    #[test]
    fn host_reads_back_the_simulated_ranges() {
        let mut arduino = ArduinoEmulator::default();
        let mut parser = IrLineParser::new();
        let mut filter = IrRangeFilter::default();
        let ranges = [0.25, f32::INFINITY, 0.6];
        let mut out = [IrRange::TooFar; 3];
        for _ in 0..20 {
            for reading in parser.feed(&arduino.line(ranges)) {
                out = filter.update(reading.unwrap().counts);
            }
        }
        assert!((out[0].metres().unwrap() - 0.25).abs() < 0.005, "{out:?}");
        assert_eq!(out[1], IrRange::TooFar);
        assert!((out[2].metres().unwrap() - 0.6).abs() < 0.02, "{out:?}");
        assert_eq!(parser.stats().lines, 20);
    }

    #[test]
    fn wire_order_is_right_centre_left() {
        let mut arduino = ArduinoEmulator::default();
        let counts = arduino.counts([0.7, 0.4, 0.15]);
        assert!(counts.right > counts.centre && counts.centre > counts.left);
        let line = String::from_utf8(arduino.line([0.7, 0.4, 0.15])).unwrap();
        assert!(
            line.starts_with(&format!(
                "R 0 {} {} {} *",
                counts.right, counts.centre, counts.left
            )),
            "{line}"
        );
    }

    #[test]
    fn lost_lines_and_resets_show_in_the_sequence() {
        let mut arduino = ArduinoEmulator::default();
        let mut parser = IrLineParser::new();
        let counts = IrCounts {
            right: 1,
            centre: 2,
            left: 3,
        };
        let mut read = |bytes: Vec<u8>| parser.feed(&bytes).next().unwrap();
        assert_eq!(read(arduino.line_from_counts(counts)).unwrap().missed, 0);
        arduino.drop_lines(3);
        assert_eq!(read(arduino.line_from_counts(counts)).unwrap().missed, 3);
        arduino.reset();
        assert_eq!(
            read(arduino.line_from_counts(counts)),
            Err(IrError::SequenceJump {
                expected: 5,
                got: 0
            })
        );
        assert_eq!(read(arduino.line_from_counts(counts)).unwrap().seq, 1);
    }
}
