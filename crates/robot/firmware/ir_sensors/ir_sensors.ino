// Reads the robot's three Sharp GP2Y0A21YK infrared range sensors and sends one line per
// reading cycle over USB serial, at 50 Hz and 115200 baud (KOBUKI.md "IR range sensors on an
// Arduino"; the paper's Arduino of section 4.1). The host side is
// crates/robot/src/ir/protocol.rs; the two must agree byte for byte:
//
//   R <seq> <right> <centre> <left> *<XX>\n
//
// seq counts lines (wrapping after 65535) so the host can tell lost lines; the three numbers
// are raw 10-bit ADC counts of A0, A1, A2; XX is the XOR of every byte before the '*', in
// upper-case hex. The host converts counts to metres and filters them: this sketch only
// measures, so a new calibration never needs a reflash.

const uint8_t SENSOR_PINS[3] = {A0, A1, A2};  // right (-30 deg), centre (0 deg), left (+30 deg)
const unsigned long PERIOD_US = 20000UL;       // 50 Hz
const long BAUD = 115200;

uint16_t seq = 0;
unsigned long next_us;

void setup() {
  Serial.begin(BAUD);
  next_us = micros();
}

// The ADC shares one sample-and-hold between its inputs: the first conversion after switching
// input can still carry the previous pin's voltage, so it is discarded.
uint16_t read_pin(uint8_t pin) {
  analogRead(pin);
  return (uint16_t)analogRead(pin);
}

void loop() {
  // Signed difference so the schedule survives micros() wrapping every 70 minutes.
  if ((long)(micros() - next_us) < 0) {
    return;
  }
  next_us += PERIOD_US;

  uint16_t counts[3];
  for (uint8_t i = 0; i < 3; i++) {
    counts[i] = read_pin(SENSOR_PINS[i]);
  }

  char line[40];
  int n = snprintf(line, sizeof line, "R %u %u %u %u ", (unsigned)seq, (unsigned)counts[0],
                   (unsigned)counts[1], (unsigned)counts[2]);
  uint8_t sum = 0;
  for (int i = 0; i < n; i++) {
    sum ^= (uint8_t)line[i];
  }
  snprintf(line + n, sizeof line - n, "*%02X\n", (unsigned)sum);
  Serial.print(line);
  seq++;
}
