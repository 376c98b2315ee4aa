//! Where the real robot's depth images come from (SPEC section 10: "a depth camera source").
//!
//! [`DepthSource`] is the seam: anything that yields the next 80×60 z-depth frame in metres,
//! 0.0 where there is no reading, exactly what the simulated camera gives
//! ([`RawSensors::depth`](mdrl_core::RawSensors::depth)). [`RawDepthReader`] is the one
//! implementation with no driver behind it: frames of raw 16-bit little-endian millimetres, the
//! format of ROS's `16UC1` depth images and of OpenNI/libfreenect2 dumps, read from any
//! [`Read`]: a file, a pipe from a camera process, a TCP socket.
//!
//! A camera frame is larger than 80×60, so each output pixel pools a block of camera pixels by
//! their **minimum valid depth**. Nearest-neighbour sampling would keep one pixel of 64 (from a
//! 640×480 camera) and could miss a chair leg or a table edge between samples; the nearest
//! obstacle in a block is what matters for avoiding it, and invalid pixels (0) do not count,
//! so a block reads 0 only when none of its pixels has a reading. Pixels outside the camera's
//! valid range (0.5 to 5 m, SPEC section 2) are treated as invalid before pooling, so the real
//! camera reads like the simulated one.

use core::fmt;
use std::io::{self, Read};
use std::sync::{Arc, Condvar, Mutex};
use std::thread;
use std::time::Duration;

use mdrl_core::{CameraConfig, FRAME_HEIGHT, FRAME_LEN, FRAME_WIDTH, Pose};

/// A source of depth frames.
pub trait DepthSource {
    /// The next frame: [`FRAME_LEN`] z-depths in metres, row-major, row 0 at the top and
    /// column 0 at the left, 0.0 where invalid. Blocks until a frame is there.
    fn next_frame(&mut self) -> Result<Vec<f32>, DepthError>;

    /// Tells the source where the robot believes it is, just before [`DepthSource::next_frame`].
    /// A camera ignores it (the default); a simulated camera renders from it.
    fn observe_pose(&mut self, _pose: Pose) {}
}

impl<S: DepthSource + ?Sized> DepthSource for Box<S> {
    fn next_frame(&mut self) -> Result<Vec<f32>, DepthError> {
        (**self).next_frame()
    }

    fn observe_pose(&mut self, pose: Pose) {
        (**self).observe_pose(pose)
    }
}

/// Keeps only the newest frame of a live stream. A camera process or a socket sends frames at
/// its own rate (30 Hz) and the robot reads one per decision (5 Hz): reading the stream in
/// order would fall further behind each step. A thread reads `source` as fast as it delivers;
/// [`DepthSource::next_frame`] returns the newest frame not returned before, waiting up to
/// `timeout` for one. A file of recorded frames wants the plain reader instead.
pub struct LatestFrame {
    shared: Arc<(Mutex<Latest>, Condvar)>,
    returned: u64,
    timeout: Duration,
}

#[derive(Default)]
struct Latest {
    frame: Option<Vec<f32>>,
    count: u64,
    error: Option<String>,
}

impl LatestFrame {
    /// Starts reading `source` on its own thread (it ends when the stream does).
    pub fn spawn(mut source: impl DepthSource + Send + 'static, timeout: Duration) -> Self {
        let shared = Arc::new((Mutex::new(Latest::default()), Condvar::new()));
        let writer = shared.clone();
        thread::spawn(move || {
            loop {
                let got = source.next_frame();
                let (lock, ready) = &*writer;
                let mut latest = lock.lock().unwrap_or_else(|e| e.into_inner());
                match got {
                    Ok(frame) => {
                        latest.frame = Some(frame);
                        latest.count += 1;
                        ready.notify_all();
                    }
                    Err(e) => {
                        latest.error = Some(e.to_string());
                        ready.notify_all();
                        return;
                    }
                }
                if Arc::strong_count(&writer) == 1 {
                    return; // nobody reads any more
                }
            }
        });
        Self {
            shared,
            returned: 0,
            timeout,
        }
    }
}

impl DepthSource for LatestFrame {
    fn next_frame(&mut self) -> Result<Vec<f32>, DepthError> {
        let (lock, ready) = &*self.shared;
        let latest = lock.lock().unwrap_or_else(|e| e.into_inner());
        let (latest, _) = ready
            .wait_timeout_while(latest, self.timeout, |l| {
                l.count == self.returned && l.error.is_none()
            })
            .unwrap_or_else(|e| e.into_inner());
        if latest.count > self.returned {
            self.returned = latest.count;
            return Ok(latest.frame.clone().expect("a counted frame is kept"));
        }
        Err(DepthError::Io(match &latest.error {
            Some(e) => io::Error::other(e.clone()),
            None => io::Error::new(
                io::ErrorKind::TimedOut,
                format!("no depth frame within {:?}", self.timeout),
            ),
        }))
    }
}

/// Why no frame could be read.
#[derive(Debug)]
pub enum DepthError {
    /// The stream ended cleanly between frames.
    EndOfStream,
    /// The stream ended inside a frame.
    ShortRead {
        /// Bytes of the frame that arrived.
        got: usize,
        /// Bytes a frame has.
        expected: usize,
    },
    /// The reader failed.
    Io(io::Error),
    /// A framed stream's frames are of another size than the one given (`--depth-size`).
    SizeMismatch {
        /// The size the stream's header says, width and height.
        stream: (usize, usize),
        /// The size given.
        given: (usize, usize),
    },
    /// A raw stream's first frame does not look like an image of the size given: its rows look
    /// `likely.0` pixels wide (crate::depth_plausibility).
    SizeLooksWrong {
        /// The size the image looks like, width and height.
        likely: (usize, usize),
        /// The size given.
        given: (usize, usize),
    },
    /// The frame size cannot work (zero, or too large to address).
    BadSize {
        /// Camera width.
        width: usize,
        /// Camera height.
        height: usize,
    },
}

impl fmt::Display for DepthError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DepthError::EndOfStream => write!(f, "depth stream ended"),
            DepthError::ShortRead { got, expected } => write!(
                f,
                "depth stream ended inside a frame: {got} of {expected} bytes"
            ),
            DepthError::Io(e) => write!(f, "depth stream read failed: {e}"),
            DepthError::SizeLooksWrong { likely, given } => write!(
                f,
                "the first frame does not look like a {}×{} image: its rows look {} pixels wide (a {}×{} camera?); check --depth-size (a raw stream carries no size, so this is judged from the image)",
                given.0, given.1, likely.0, likely.0, likely.1
            ),
            DepthError::SizeMismatch { stream, given } => write!(
                f,
                "the stream's frames are {}×{} pixels, not the {}×{} given (--depth-size)",
                stream.0, stream.1, given.0, given.1
            ),
            DepthError::BadSize { width, height } => {
                write!(f, "depth frames of {width}×{height} pixels cannot be read")
            }
        }
    }
}

impl std::error::Error for DepthError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            DepthError::Io(e) => Some(e),
            _ => None,
        }
    }
}

/// Reads frames of `width`×`height` little-endian u16 millimetres from `R` and pools them to
/// 80×60 metres.
#[derive(Debug)]
pub struct RawDepthReader<R> {
    reader: R,
    width: usize,
    height: usize,
    min_m: f32,
    max_m: f32,
    buf: Vec<u8>,
    /// Whether the first frame's plausibility was checked (crate::depth_plausibility).
    checked: bool,
}

impl<R: Read> RawDepthReader<R> {
    /// A reader of `width`×`height` frames with the camera's default valid range.
    pub fn new(reader: R, width: usize, height: usize) -> Result<Self, DepthError> {
        Self::with_range(reader, width, height, &CameraConfig::default())
    }

    /// A reader that keeps depths within `camera`'s `min_range_m..=max_range_m`.
    pub fn with_range(
        reader: R,
        width: usize,
        height: usize,
        camera: &CameraConfig,
    ) -> Result<Self, DepthError> {
        let bytes = width
            .checked_mul(height)
            .and_then(|n| n.checked_mul(2))
            .filter(|&n| n > 0)
            .ok_or(DepthError::BadSize { width, height })?;
        Ok(Self {
            reader,
            width,
            height,
            min_m: camera.min_range_m,
            max_m: camera.max_range_m,
            buf: vec![0; bytes],
            checked: false,
        })
    }

    /// Bytes one camera frame takes on the stream.
    pub fn frame_bytes(&self) -> usize {
        self.buf.len()
    }

    /// Gives the reader back.
    pub fn into_inner(self) -> R {
        self.reader
    }

    fn fill(&mut self) -> Result<(), DepthError> {
        read_whole(&mut self.reader, &mut self.buf)
    }
}

/// Fills `out` from `reader`: [`DepthError::EndOfStream`] when the stream ends before its first
/// byte, [`DepthError::ShortRead`] when it ends inside.
pub(crate) fn read_whole(reader: &mut impl Read, out: &mut [u8]) -> Result<(), DepthError> {
    let mut got = 0;
    while got < out.len() {
        match reader.read(&mut out[got..]) {
            Ok(0) if got == 0 => return Err(DepthError::EndOfStream),
            Ok(0) => {
                return Err(DepthError::ShortRead {
                    got,
                    expected: out.len(),
                });
            }
            Ok(n) => got += n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(DepthError::Io(e)),
        }
    }
    Ok(())
}

impl<R: Read> DepthSource for RawDepthReader<R> {
    fn next_frame(&mut self) -> Result<Vec<f32>, DepthError> {
        self.fill()?;
        if !self.checked {
            self.checked = true;
            let pixels: Vec<u16> = self
                .buf
                .chunks_exact(2)
                .map(|b| u16::from_le_bytes([b[0], b[1]]))
                .collect();
            if let Some(width) = crate::depth_plausibility::likely_width(&pixels, self.width) {
                return Err(DepthError::SizeLooksWrong {
                    likely: (width, pixels.len() / width),
                    given: (self.width, self.height),
                });
            }
        }
        Ok(pool_millimetres(
            &self.buf,
            self.width,
            self.height,
            self.min_m..=self.max_m,
        ))
    }
}

/// One camera frame of `width`×`height` little-endian u16 millimetres in `bytes`, as an 80×60
/// frame in metres: depths outside `valid` count as no reading, then blocks are min-pooled.
pub(crate) fn pool_millimetres(
    bytes: &[u8],
    width: usize,
    height: usize,
    valid: core::ops::RangeInclusive<f32>,
) -> Vec<f32> {
    let metres = |mm: u16| {
        let m = mm as f32 / 1000.0;
        if valid.contains(&m) { m } else { 0.0 }
    };
    min_pool(width, height, |col, row| {
        let i = 2 * (row * width + col);
        metres(u16::from_le_bytes([bytes[i], bytes[i + 1]]))
    })
}

/// The source columns (or rows) output cell `i` of `out` covers among `n`: at least one, so a
/// camera smaller than 80×60 is upsampled by repetition.
fn span(i: usize, out: usize, n: usize) -> core::ops::Range<usize> {
    let start = i * n / out;
    let end = ((i + 1) * n / out).max(start + 1).min(n);
    start..end
}

/// Pools a `width`×`height` image (read through `depth`) into an 80×60 frame by the smallest
/// non-zero value of each block, 0 when the block has none.
fn min_pool(width: usize, height: usize, depth: impl Fn(usize, usize) -> f32) -> Vec<f32> {
    let mut out = Vec::with_capacity(FRAME_LEN);
    for r in 0..FRAME_HEIGHT {
        let rows = span(r, FRAME_HEIGHT, height);
        for c in 0..FRAME_WIDTH {
            let cols = span(c, FRAME_WIDTH, width);
            let mut best = f32::INFINITY;
            for row in rows.clone() {
                for col in cols.clone() {
                    let d = depth(col, row);
                    if d > 0.0 && d < best {
                        best = d;
                    }
                }
            }
            out.push(if best.is_finite() { best } else { 0.0 });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame_bytes(width: usize, height: usize, mm: impl Fn(usize, usize) -> u16) -> Vec<u8> {
        let mut out = Vec::with_capacity(width * height * 2);
        for row in 0..height {
            for col in 0..width {
                out.extend_from_slice(&mm(col, row).to_le_bytes());
            }
        }
        out
    }

    #[test]
    fn a_native_80x60_frame_passes_through_in_metres() {
        let bytes = frame_bytes(80, 60, |c, r| 1000 + (r * 80 + c) as u16);
        let mut src = RawDepthReader::new(&bytes[..], 80, 60).unwrap();
        let frame = src.next_frame().unwrap();
        assert_eq!(frame.len(), FRAME_LEN);
        assert!((frame[0] - 1.0).abs() < 1e-6);
        assert!((frame[81] - 1.081).abs() < 1e-6, "row 1, column 1");
        assert!(matches!(src.next_frame(), Err(DepthError::EndOfStream)));
    }

    #[test]
    fn a_640x480_frame_min_pools_valid_pixels_into_8x8_blocks() {
        let bytes = frame_bytes(640, 480, |c, r| match (c / 8, r / 8) {
            // Block (0, 0): 3 m everywhere but one 1.2 m pixel: the near obstacle wins.
            (0, 0) if c == 5 && r == 6 => 1200,
            (0, 0) => 3000,
            // Block (1, 0): all invalid.
            (1, 0) => 0,
            // Block (2, 0): zeros and out-of-range readings do not count against 2 m.
            (2, 0) if c % 2 == 0 => 0,
            (2, 0) if c % 3 == 0 => 300,
            (2, 0) if c == 17 => 9000,
            _ => 2000,
        });
        let frame = RawDepthReader::new(&bytes[..], 640, 480)
            .unwrap()
            .next_frame()
            .unwrap();
        assert!((frame[0] - 1.2).abs() < 1e-6, "{}", frame[0]);
        assert_eq!(frame[1], 0.0, "a block with no reading is invalid");
        assert!((frame[2] - 2.0).abs() < 1e-6, "{}", frame[2]);
        assert!((frame[FRAME_LEN - 1] - 2.0).abs() < 1e-6);
    }

    #[test]
    fn a_small_frame_is_upsampled_by_repetition() {
        let bytes = frame_bytes(40, 30, |c, _| if c < 20 { 1000 } else { 4000 });
        let frame = RawDepthReader::new(&bytes[..], 40, 30)
            .unwrap()
            .next_frame()
            .unwrap();
        assert!((frame[39] - 1.0).abs() < 1e-6 && (frame[40] - 4.0).abs() < 1e-6);
    }

    #[test]
    fn short_reads_and_bad_sizes_are_clear_errors() {
        let bytes = frame_bytes(80, 60, |_, _| 1000);
        let mut src = RawDepthReader::new(&bytes[..9000], 80, 60).unwrap();
        match src.next_frame() {
            Err(DepthError::ShortRead { got, expected }) => {
                assert_eq!((got, expected), (9000, 9600));
            }
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            RawDepthReader::new(&bytes[..], 0, 60),
            Err(DepthError::BadSize { .. })
        ));
        assert!(
            DepthError::ShortRead {
                got: 1,
                expected: 2
            }
            .to_string()
            .contains("1 of 2")
        );
    }

    #[test]
    fn reads_across_a_reader_that_returns_a_few_bytes_at_a_time() {
        struct Trickle<'a>(&'a [u8]);
        impl Read for Trickle<'_> {
            fn read(&mut self, out: &mut [u8]) -> io::Result<usize> {
                let n = out.len().min(7).min(self.0.len());
                out[..n].copy_from_slice(&self.0[..n]);
                self.0 = &self.0[n..];
                Ok(n)
            }
        }
        let mut bytes = frame_bytes(80, 60, |_, _| 600);
        bytes.extend(frame_bytes(80, 60, |_, _| 700));
        let mut src = RawDepthReader::new(Trickle(&bytes), 80, 60).unwrap();
        assert!((src.next_frame().unwrap()[10] - 0.6).abs() < 1e-6);
        assert!((src.next_frame().unwrap()[10] - 0.7).abs() < 1e-6);
        assert!(matches!(src.next_frame(), Err(DepthError::EndOfStream)));
    }
}
