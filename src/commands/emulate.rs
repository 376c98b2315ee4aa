//! `mdrl emulate`: a Kobuki and the IR Arduino on pseudo-terminals, over the real byte
//! protocols, backed by the simulator, so that `mdrl robot` runs unchanged without hardware
//! (issue: the real robot).
//!
//! Every 20 ms (the boards' rate) it reads the host's commands from the Kobuki's pty, drives
//! the simulated robot 20 ms with the BaseControl in force, and writes a feedback frame:
//! encoders from how far each simulated wheel really rolled, the centre bumper when the move
//! was blocked, a battery that drains (or charges on the dock). It writes an IR line of the
//! simulated ranges through the inverse Sharp curve to the Arduino's pty, and ten times a
//! second a depth frame of the simulated camera (80×60 little-endian u16 millimetres, framed
//! with its size, a sequence number and a hash: `mdrl_robot::depth_frame`) to every client of a
//! local TCP port.
//!
//! Standard output is a log of JSON lines, the first of which (`"event":"ready"`) names the
//! device paths and the depth source; standard input takes commands, one per line, to act on
//! the devices (see [`COMMANDS`]).

use std::io::{BufRead, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use mdrl_core::{Body, FRAME_HEIGHT, FRAME_WIDTH, RawSensors, Rng};
use mdrl_robot::depth_frame;
use mdrl_robot::emulator::{ArduinoEmulator, BatteryModel, HostEvent, KobukiEmulator, PowerSource};
use mdrl_robot::kobuki::feedback::{BATTERY_FULL_V, Bumpers, Cliffs, WheelDrops};
use mdrl_robot::kobuki::odometry::WheelTravel;
use mdrl_robot::serial::{Pty, is_quiet};
use mdrl_sim::{SimBody, SimConfig};
use serde_json::json;

use crate::cli::EmulateArgs;
use crate::log_clock::unix_s;
use crate::world_arg;

/// The boards' cycle.
const TICK: Duration = Duration::from_millis(20);
/// Ticks between depth frames (10 Hz).
const DEPTH_EVERY: u64 = 5;

/// What standard input accepts.
pub const COMMANDS: &str = "charge | adapter | unplug | battery VOLTS | bump [MS] | \
                            wheel-drop on|off | garbage kobuki|ranges BYTES | quit";

fn log(mut event: serde_json::Value) {
    event["t"] = json!(unix_s());
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{event}");
    let _ = out.flush();
}

pub fn run(args: EmulateArgs) -> Result<(), String> {
    let world = world_arg::resolve(&args.world)?;
    let mut config = SimConfig::default();
    config.robot.control_period_s = TICK.as_secs_f32();
    config.substeps = 1;
    let world_name = world.name.clone();
    let mut sim = SimBody::new(world, config, args.seed).map_err(|e| format!("--world: {e}"))?;
    if !(args.battery.is_finite() && (0.0..=25.5).contains(&args.battery)) {
        return Err(format!(
            "--battery: {} V is not a voltage the base can report (0 to 25.5)",
            args.battery
        ));
    }
    if !(0.0..=1.0).contains(&args.turn_slip) {
        return Err(format!(
            "--turn-slip: {} is not a share of the turn (0 to 1)",
            args.turn_slip
        ));
    }
    let mut base = KobukiEmulator::new(BatteryModel {
        initial_v: args.battery,
        drain_v_per_s: args.drain,
        charge_v_per_s: args.charge_rate,
        full_v: BATTERY_FULL_V,
    })
    .with_turn_slip(args.turn_slip);
    let mut arduino = ArduinoEmulator::default();
    let mut kobuki_pty = Pty::open(Duration::ZERO).map_err(|e| format!("opening a pty: {e}"))?;
    let mut ir_pty = Pty::open(Duration::ZERO).map_err(|e| format!("opening a pty: {e}"))?;
    let listener = TcpListener::bind(("127.0.0.1", args.depth_port))
        .map_err(|e| format!("--depth-port {}: {e}", args.depth_port))?;
    listener
        .set_nonblocking(true)
        .map_err(|e| format!("--depth-port: {e}"))?;
    let depth_addr = listener.local_addr().map_err(|e| e.to_string())?;

    let quit = Arc::new(AtomicBool::new(false));
    {
        let quit = quit.clone();
        ctrlc::set_handler(move || quit.store(true, Ordering::SeqCst))
            .map_err(|e| format!("cannot watch for Ctrl-C: {e}"))?;
    }
    let commands = stdin_commands();
    log(json!({
        "event": "ready",
        "world": world_name,
        "kobuki": kobuki_pty.path(),
        "ranges": ir_pty.path(),
        "depth": format!("tcp:{depth_addr}"),
        "depth_size": "80x60",
    }));
    eprintln!(
        "emulating a Kobuki on {} and the IR Arduino on {} in world {world_name}; depth on tcp:{depth_addr}\n\
         try: mdrl robot --kobuki {} --ranges {} --depth tcp:{depth_addr} --depth-size 80x60 --weights FILE\n\
         commands on standard input: {COMMANDS}",
        kobuki_pty.path(),
        ir_pty.path(),
        kobuki_pty.path(),
        ir_pty.path(),
    );

    let mut sensors = RawSensors::blank([0.0; 3]);
    let mut clients: Vec<TcpStream> = Vec::new();
    let mut depth_sequence: u32 = 0;
    let mut garbage_rng = Rng::for_stream(args.seed, 99);
    let mut last_command = base.command();
    let mut last_battery = (u8::MAX, base.core_sensors().charger);
    let mut forced_bump_until: Option<Instant> = None;
    let mut was_bumped = false;
    let mut wheel_dropped = false;
    let mut buf = [0u8; 1024];
    let mut next = Instant::now();
    let mut tick: u64 = 0;
    while !quit.load(Ordering::SeqCst) {
        // The host's bytes.
        loop {
            match kobuki_pty.device().read(&mut buf) {
                Ok(0) => break,
                Ok(n) => base.receive(&buf[..n]),
                Err(e) if is_quiet(&e) => break,
                // EIO: no host has the pty open; nothing to read.
                Err(_) => break,
            }
        }
        for event in base.take_events() {
            match event {
                HostEvent::Command(c) => {
                    log(json!({"event": "host_command", "command": format!("{c:?}")}))
                }
                HostEvent::BadFrame(e) => {
                    log(json!({"event": "bad_frame", "error": format!("{e:?}")}))
                }
                HostEvent::BadCommand(e) => {
                    log(json!({"event": "bad_command", "error": format!("{e:?}")}))
                }
            }
        }
        if base.command() != last_command {
            last_command = base.command();
            log(json!({
                "event": "command",
                "speed_mm_s": last_command.speed_mm_s,
                "radius_mm": last_command.radius_mm,
            }));
        }

        // The test's or the operator's commands.
        while let Ok(line) = commands.try_recv() {
            match apply(
                &line,
                &mut base,
                &mut garbage_rng,
                &mut kobuki_pty,
                &mut ir_pty,
            ) {
                Ok(Effect::Quit) => quit.store(true, Ordering::SeqCst),
                Ok(Effect::Bump(ms)) => {
                    forced_bump_until = Some(Instant::now() + Duration::from_millis(ms));
                }
                Ok(Effect::WheelDrop(on)) => {
                    wheel_dropped = on;
                    let drops = WheelDrops(if on { WheelDrops::LEFT } else { 0 });
                    base.set_hazards(drops, Cliffs(0));
                }
                Ok(Effect::None) => {}
                Err(message) => log(json!({"event": "error", "input": line, "error": message})),
            }
        }

        // 20 ms of the simulated robot on the command in force.
        let before = sim.stats().wheel_travel_m;
        let twist = if wheel_dropped {
            mdrl_core::Twist::STOP // a lifted robot's wheels spin in the air
        } else {
            base.commanded_twist()
        };
        let collided = sim.drive(twist).map_err(|e| e.to_string())?.collided;
        let after = sim.stats().wheel_travel_m;
        let forced = forced_bump_until.is_some_and(|until| Instant::now() < until);
        let bumped = collided || forced;
        base.set_bumpers(Bumpers(if bumped { Bumpers::CENTRE } else { 0 }));
        if bumped && !was_bumped {
            let pose = sim.pose();
            log(json!({"event": "bump", "forced": forced, "x": pose.x, "y": pose.y}));
        }
        was_bumped = bumped;
        base.advance(
            TICK,
            WheelTravel {
                left_m: after[0] - before[0],
                right_m: after[1] - before[1],
            },
        );
        let core = base.core_sensors();
        if (core.battery_decivolts, core.charger) != last_battery {
            last_battery = (core.battery_decivolts, core.charger);
            let charger = if core.charger.is_charged() {
                "charged"
            } else if core.charger.is_charging() {
                "charging"
            } else {
                "discharging"
            };
            log(json!({"event": "battery", "volts": core.battery_volts(), "charger": charger}));
        }
        // Nobody reading (no host yet, or the buffer full) loses the bytes, as on a real line.
        let _ = kobuki_pty.device().write_all(&base.feedback_frame());

        sim.sense_into(&mut sensors);
        let _ = ir_pty.device().write_all(&arduino.line(sensors.ranges));

        if tick.is_multiple_of(DEPTH_EVERY) {
            while let Ok((stream, _)) = listener.accept() {
                if stream.set_nonblocking(false).is_ok()
                    && stream.set_write_timeout(Some(TICK * 5)).is_ok()
                {
                    log(json!({"event": "depth_client"}));
                    clients.push(stream);
                }
            }
            if !clients.is_empty() {
                // Framed (mdrl_robot::depth_frame): the size, a sequence number and a hash
                // before each frame, so the robot can check --depth-size and a cut frame.
                let millimetres: Vec<u16> = sensors
                    .depth
                    .iter()
                    .map(|&m| (m * 1000.0).round().clamp(0.0, 65_535.0) as u16)
                    .collect();
                let bytes = depth_frame::encode(
                    FRAME_WIDTH as u16,
                    FRAME_HEIGHT as u16,
                    depth_sequence,
                    &millimetres,
                );
                depth_sequence = depth_sequence.wrapping_add(1);
                clients.retain_mut(|c| c.write_all(&bytes).is_ok());
            }
        }
        if tick.is_multiple_of(50) {
            let pose = sim.pose();
            let stats = sim.stats();
            log(json!({
                "event": "pose",
                "x": pose.x, "y": pose.y, "yaw": pose.yaw,
                "collisions": stats.collisions,
                "commands": base.commands_received(),
            }));
        }
        tick += 1;
        next += TICK;
        let now = Instant::now();
        if next > now {
            std::thread::sleep(next - now);
        } else if now - next > TICK * 10 {
            next = now; // fell far behind (a stopped process): start a new grid
        }
    }
    log(json!({"event": "quit"}));
    Ok(())
}

enum Effect {
    None,
    Quit,
    Bump(u64),
    WheelDrop(bool),
}

fn apply(
    line: &str,
    base: &mut KobukiEmulator,
    rng: &mut Rng,
    kobuki: &mut Pty,
    ir: &mut Pty,
) -> Result<Effect, String> {
    let words: Vec<&str> = line.split_whitespace().collect();
    let number = |i: usize, what: &str| -> Result<f64, String> {
        words
            .get(i)
            .ok_or_else(|| format!("{} needs {what}", words[0]))?
            .parse::<f64>()
            .map_err(|_| format!("{what}: not a number: {}", words[i]))
    };
    match words.as_slice() {
        [] => Ok(Effect::None),
        ["quit"] => Ok(Effect::Quit),
        ["charge"] => {
            base.set_power(PowerSource::Dock);
            Ok(Effect::None)
        }
        ["adapter"] => {
            base.set_power(PowerSource::Adapter);
            Ok(Effect::None)
        }
        ["unplug"] => {
            base.set_power(PowerSource::Battery);
            Ok(Effect::None)
        }
        ["battery", _] => {
            let volts = number(1, "volts")?;
            if !(0.0..=25.5).contains(&volts) {
                return Err(format!("{volts} V is out of 0 to 25.5"));
            }
            base.set_battery_volts(volts as f32);
            Ok(Effect::None)
        }
        ["bump"] => Ok(Effect::Bump(100)),
        ["bump", _] => Ok(Effect::Bump(number(1, "milliseconds")? as u64)),
        ["wheel-drop", "on"] => Ok(Effect::WheelDrop(true)),
        ["wheel-drop", "off"] => Ok(Effect::WheelDrop(false)),
        ["garbage", which @ ("kobuki" | "ranges"), _] => {
            let n = number(2, "bytes")? as usize;
            let bytes = garbage(rng, n);
            let port = if *which == "kobuki" { kobuki } else { ir };
            let _ = port.device().write_all(&bytes);
            log(json!({"event": "garbage", "line": which, "bytes": n}));
            Ok(Effect::None)
        }
        _ => Err(format!("unknown command (commands: {COMMANDS})")),
    }
}

/// Random bytes laced with what the parsers look for (frame headers, line starts, checksum
/// marks, newlines), so that garbage tests resynchronisation and not only skipping.
fn garbage(rng: &mut Rng, n: usize) -> Vec<u8> {
    const TRAPS: [&[u8]; 5] = [
        &[0xAA, 0x55],
        &[0xAA, 0x55, 0x0F, 0x01],
        b"R 1 ",
        b"*7A\n",
        b"\n",
    ];
    let mut out = Vec::with_capacity(n + 8);
    while out.len() < n {
        if rng.below(8) == 0 {
            out.extend_from_slice(TRAPS[rng.below(TRAPS.len() as u32) as usize]);
        } else {
            out.push(rng.below(256) as u8);
        }
    }
    out.truncate(n);
    out
}

/// Lines of standard input, read on their own thread.
fn stdin_commands() -> mpsc::Receiver<String> {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in std::io::stdin().lock().lines() {
            let Ok(line) = line else { return };
            if tx.send(line).is_err() {
                return;
            }
        }
    });
    rx
}
