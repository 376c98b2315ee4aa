//! The Arduino sketch and the host's parser must agree byte for byte, and nothing here can run
//! the sketch; this pins the parts of it that make the format, so a change to one side fails
//! until the other follows.

const SKETCH: &str = include_str!("../firmware/ir_sensors/ir_sensors.ino");

#[test]
fn sketch_writes_the_line_format_the_host_parses() {
    assert!(
        SKETCH.contains(r#""R %u %u %u %u ""#),
        "body: R, seq, right, centre, left, each after one space, then a space"
    );
    assert!(
        SKETCH.contains(r#""*%02X\n""#),
        "checksum: '*', two upper-case hex digits, '\\n'"
    );
    assert!(
        SKETCH.contains("sum ^= (uint8_t)line[i]")
            && SKETCH.contains("for (int i = 0; i < n; i++)"),
        "the checksum XORs every byte before the '*'"
    );
}

#[test]
fn sketch_reads_right_centre_left_at_50_hz_and_115200_baud() {
    assert!(SKETCH.contains(
        "SENSOR_PINS[3] = {A0, A1, A2};  // right (-30 deg), centre (0 deg), left (+30 deg)"
    ));
    assert!(SKETCH.contains("PERIOD_US = 20000UL"));
    assert!(SKETCH.contains("BAUD = 115200"));
}

#[test]
fn the_sketch_format_parses_with_the_host_parser() {
    // What the sketch's two snprintf calls produce for seq 7 and counts 1023, 512, 0.
    let body = "R 7 1023 512 0 ";
    let sum = body.bytes().fold(0u8, |a, b| a ^ b);
    let line = format!("{body}*{sum:02X}\n");
    let got: Vec<_> = mdrl_robot::IrLineParser::new()
        .feed(line.as_bytes())
        .collect();
    let reading = got[0].expect("parses");
    assert_eq!(reading.seq, 7);
    assert_eq!(
        (
            reading.counts.right,
            reading.counts.centre,
            reading.counts.left
        ),
        (1023, 512, 0)
    );
}
