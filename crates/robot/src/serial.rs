//! Opening the real ports: the Kobuki's and the Arduino's USB serial lines (115200 8N1,
//! KOBUKI.md), and, for the emulator, pseudo-terminal pairs that look like them.
//!
//! Everything else in the crate takes a [`Link`] (any `Read + Write + Send`), so tests use
//! in-memory links and the emulator a pseudo-terminal; only this module knows about ports.

use std::io::{self, Read, Write};
use std::time::Duration;

/// Baud rate of both boards.
pub const BAUD: u32 = 115_200;

/// How long a read of the Kobuki's port waits for bytes before its link thread looks at the
/// send deadline again: the thread sends when a read returns, so this bounds how late a send
/// can be while the base is silent (`KobukiBody`).
pub const KOBUKI_READ_TIMEOUT: Duration = Duration::from_millis(2);

/// How long a read of the Arduino's port waits (its thread only reads).
pub const IR_READ_TIMEOUT: Duration = Duration::from_millis(10);

/// A byte link to a device. Reads should time out (return [`io::ErrorKind::TimedOut`] or
/// [`io::ErrorKind::WouldBlock`]) rather than block for ever, so the thread that owns the link
/// can keep sending commands while the device is silent.
pub trait Link: Read + Write + Send {}

impl<T: Read + Write + Send> Link for T {}

/// Whether a read error only means "nothing yet".
pub fn is_quiet(error: &io::Error) -> bool {
    matches!(
        error.kind(),
        io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock | io::ErrorKind::Interrupted
    )
}

/// Opens the serial port at `path` (a USB adapter such as `/dev/ttyUSB0`, or the device path a
/// `mdrl emulate` printed) at 115200 8N1, raw, with reads that give up after `timeout`.
pub fn open_port(path: &str, timeout: Duration) -> io::Result<Box<dyn Link>> {
    let port = serialport::new(path, BAUD)
        .data_bits(serialport::DataBits::Eight)
        .parity(serialport::Parity::None)
        .stop_bits(serialport::StopBits::One)
        .flow_control(serialport::FlowControl::None)
        .timeout(timeout)
        .open()
        .map_err(io::Error::from)?;
    Ok(Box::new(port))
}

/// A pseudo-terminal pair: the device's end ([`Pty::device`]) and the path of the host's end,
/// which a host opens like a serial port. The host's end stays open here too, so a host may
/// close and reopen it without the device seeing the line drop.
#[cfg(unix)]
pub struct Pty {
    device: serialport::TTYPort,
    _host: serialport::TTYPort,
    path: String,
}

#[cfg(unix)]
impl Pty {
    /// Opens a new pair in raw mode. `timeout` bounds the device end's reads and writes: a write
    /// that cannot go out within it (no host reading, the buffer full) fails with `TimedOut`,
    /// as bytes on a line nobody listens to are lost.
    pub fn open(timeout: Duration) -> io::Result<Self> {
        let (mut device, host) = serialport::TTYPort::pair().map_err(io::Error::from)?;
        serialport::SerialPort::set_timeout(&mut device, timeout).map_err(io::Error::from)?;
        let path = serialport::SerialPort::name(&host)
            .ok_or_else(|| io::Error::other("the pseudo-terminal has no name"))?;
        Ok(Self {
            device,
            _host: host,
            path,
        })
    }

    /// The path of the host's end, e.g. `/dev/pts/3`.
    pub fn path(&self) -> &str {
        &self.path
    }

    /// The device's end, to read what the host wrote and write what the device sends.
    pub fn device(&mut self) -> &mut serialport::TTYPort {
        &mut self.device
    }
}
