//! CDR payloads as rosbag2 stores them: the 4-byte encapsulation header (`00 01 00 00`, plain
//! CDR little endian) and then the body. Alignment counts from the end of the header, which is
//! what the serializer does when it starts counting at the body.
//!
//! Two encoders: serde's (`cdr_encoding`, any type; the recorder) and [`CdrEncode`], written by
//! hand for the plant's messages. The offline bag writes ~1.8 M messages per WLTC, and the serde
//! path costs ~4× as much per message (a profile: one trait call per field and array element);
//! a test keeps the two byte for byte equal.

use byteorder::LittleEndian;
use serde::de::DeserializeOwned;
use serde::Serialize;

use ev_msgs::{BatteryState, Clock, DriverCommand, Float64, Header, Odometry, Time, VehicleState};

/// CDR_LE encapsulation, options 0.
pub const ENCAPSULATION: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// A payload that cannot be decoded.
#[derive(Debug, thiserror::Error)]
pub enum CdrError {
    #[error("payload of {0} bytes is shorter than the CDR header")]
    Short(usize),
    #[error("unsupported CDR encapsulation {0:02x?} (only little-endian plain CDR)")]
    Encapsulation([u8; 4]),
    #[error("CDR: {0}")]
    Body(#[from] cdr_encoding::Error),
}

/// Encode `message` into `buf` (cleared first). Reusing one buffer per writer keeps encoding
/// free of allocations once the buffer has grown to the largest message.
pub fn encode_into<M: Serialize>(buf: &mut Vec<u8>, message: &M) -> Result<(), CdrError> {
    buf.clear();
    buf.extend_from_slice(&ENCAPSULATION);
    cdr_encoding::to_writer::<M, LittleEndian, _>(&mut *buf, message)?;
    Ok(())
}

/// Decode a payload written by [`encode_into`] (or by any ROS 2 publisher on little endian).
pub fn decode<M: DeserializeOwned>(payload: &[u8]) -> Result<M, CdrError> {
    let header: [u8; 4] = payload
        .get(..4)
        .and_then(|h| h.try_into().ok())
        .ok_or(CdrError::Short(payload.len()))?;
    if header[..2] != ENCAPSULATION[..2] {
        return Err(CdrError::Encapsulation(header));
    }
    let (message, _) = cdr_encoding::from_bytes::<M, LittleEndian>(&payload[4..])?;
    Ok(message)
}

/// Plain little-endian CDR written straight into a buffer: primitives aligned to their size
/// (counted from the start of the body), strings with length and NUL, sequences with a count.
pub struct CdrWriter<'a> {
    buf: &'a mut Vec<u8>,
    origin: usize,
}

impl<'a> CdrWriter<'a> {
    /// Append the encapsulation header to `buf`; the body follows it.
    pub fn new(buf: &'a mut Vec<u8>) -> Self {
        buf.extend_from_slice(&ENCAPSULATION);
        let origin = buf.len();
        Self { buf, origin }
    }

    #[inline]
    fn align(&mut self, n: usize) {
        let pad = (n - (self.buf.len() - self.origin) % n) % n;
        self.buf.resize(self.buf.len() + pad, 0);
    }

    #[inline]
    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }

    #[inline]
    pub fn bool(&mut self, v: bool) {
        self.buf.push(u8::from(v));
    }

    #[inline]
    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    #[inline]
    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    #[inline]
    pub fn f32(&mut self, v: f32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    #[inline]
    pub fn u64(&mut self, v: u64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    #[inline]
    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// A fixed-size array (`float64[N]`): no length on the wire.
    pub fn f64_array(&mut self, values: &[f64]) {
        self.align(8);
        for v in values {
            self.buf.extend_from_slice(&v.to_le_bytes());
        }
    }

    pub fn f32_sequence(&mut self, values: &[f32]) {
        self.u32(values.len() as u32);
        for v in values {
            self.buf.extend_from_slice(&v.to_le_bytes());
        }
    }

    pub fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }
}

/// A message the bag writer can encode without serde.
pub trait CdrEncode {
    fn encode(&self, w: &mut CdrWriter<'_>);
}

/// Append `message` as a payload (encapsulation header, body) to `buf`.
pub fn encode_payload<M: CdrEncode>(buf: &mut Vec<u8>, message: &M) {
    message.encode(&mut CdrWriter::new(buf));
}

impl CdrEncode for Time {
    fn encode(&self, w: &mut CdrWriter<'_>) {
        w.i32(self.sec);
        w.u32(self.nanosec);
    }
}

impl CdrEncode for Header {
    fn encode(&self, w: &mut CdrWriter<'_>) {
        self.stamp.encode(w);
        w.string(&self.frame_id);
    }
}

impl CdrEncode for Float64 {
    fn encode(&self, w: &mut CdrWriter<'_>) {
        w.f64(self.data);
    }
}

impl CdrEncode for Clock {
    fn encode(&self, w: &mut CdrWriter<'_>) {
        self.clock.encode(w);
    }
}

impl CdrEncode for DriverCommand {
    fn encode(&self, w: &mut CdrWriter<'_>) {
        self.header.encode(w);
        w.f64(self.accelerator);
        w.f64(self.brake);
    }
}

impl CdrEncode for Odometry {
    fn encode(&self, w: &mut CdrWriter<'_>) {
        self.header.encode(w);
        w.string(&self.child_frame_id);
        let (p, o) = (&self.pose.position, &self.pose.orientation);
        w.f64_array(&[p.x, p.y, p.z, o.x, o.y, o.z, o.w]);
        w.f64_array(&self.pose.covariance.0);
        let (l, a) = (&self.twist.linear, &self.twist.angular);
        w.f64_array(&[l.x, l.y, l.z, a.x, a.y, a.z]);
        w.f64_array(&self.twist.covariance.0);
    }
}

impl CdrEncode for BatteryState {
    fn encode(&self, w: &mut CdrWriter<'_>) {
        self.header.encode(w);
        for v in [
            self.voltage,
            self.temperature,
            self.current,
            self.charge,
            self.capacity,
            self.design_capacity,
            self.percentage,
        ] {
            w.f32(v);
        }
        w.u8(self.power_supply_status);
        w.u8(self.power_supply_health);
        w.u8(self.power_supply_technology);
        w.bool(self.present);
        w.f32_sequence(&self.cell_voltage);
        w.f32_sequence(&self.cell_temperature);
        w.string(&self.location);
        w.string(&self.serial_number);
    }
}

impl CdrEncode for VehicleState {
    fn encode(&self, w: &mut CdrWriter<'_>) {
        let s = self;
        s.header.encode(w);
        w.u64(s.step);
        w.f64_array(&[
            s.reference_speed_mps,
            s.speed_mps,
            s.acceleration_mps2,
            s.distance_m,
            s.accelerator_cmd,
            s.brake_cmd,
            s.motor_speed_rpm,
            s.motor_torque_nm,
            s.tractive_force_n,
            s.aero_force_n,
            s.rolling_force_n,
            s.grade_force_n,
            s.regen_brake_force_n,
            s.friction_brake_force_n,
            s.regen_fraction,
            s.friction_fraction,
            s.battery_power_w,
            s.pack_voltage_v,
            s.pack_current_a,
            s.soc,
            s.energy_used_wh,
            s.wh_per_km,
            s.range_estimate_km,
        ]);
        for flag in [
            s.limit_motor_torque,
            s.limit_motor_power,
            s.limit_motor_rpm,
            s.limit_battery_power,
            s.limit_regen_power,
            s.battery_empty,
            s.battery_full,
            s.command_timed_out,
        ] {
            w.bool(flag);
        }
        w.u32(s.rejected_commands);
        w.u32(s.clamped_commands);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ev_msgs::Vector3;

    #[test]
    fn float64_is_header_then_eight_bytes() {
        let mut buf = Vec::new();
        encode_into(&mut buf, &Float64 { data: 1.5 }).unwrap();
        let mut expected = ENCAPSULATION.to_vec();
        expected.extend_from_slice(&1.5f64.to_le_bytes());
        assert_eq!(buf, expected);
        assert_eq!(decode::<Float64>(&buf).unwrap().data, 1.5);
    }

    #[test]
    fn strings_and_sequences_round_trip_in_a_reused_buffer() {
        let msg = BatteryState {
            header: Header {
                stamp: Time { sec: 3, nanosec: 7 },
                frame_id: "battery".into(),
            },
            voltage: 350.5,
            cell_voltage: vec![3.6; 96],
            location: "traction_pack".into(),
            ..BatteryState::default()
        };
        let mut buf = Vec::new();
        encode_into(&mut buf, &Float64 { data: 0.0 }).unwrap();
        encode_into(&mut buf, &msg).unwrap();
        assert_eq!(decode::<BatteryState>(&buf).unwrap(), msg);
        assert!(matches!(
            decode::<Float64>(&[0, 1]),
            Err(CdrError::Short(2))
        ));
        assert!(matches!(
            decode::<Float64>(&[0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]),
            Err(CdrError::Encapsulation(_))
        ));
    }

    /// The hand-written encoder and serde's give the same bytes, for every type the plant
    /// writes, with frame ids of every length modulo 4 (string padding shifts what follows).
    #[test]
    fn hand_written_cdr_equals_serde_cdr() {
        fn same<M: CdrEncode + Serialize>(message: &M) {
            let (mut hand, mut serde) = (vec![0xAA; 3], Vec::new());
            encode_payload(&mut hand, message);
            encode_into(&mut serde, message).unwrap();
            assert_eq!(&hand[3..], &serde[..]);
        }
        for frame in ["", "a", "od", "odo", "odom", "battery"] {
            let header = Header {
                stamp: Time {
                    sec: -3,
                    nanosec: 999_999_999,
                },
                frame_id: frame.into(),
            };
            same(&Float64 { data: -0.1 });
            same(&Clock {
                clock: header.stamp,
            });
            same(&DriverCommand {
                header: header.clone(),
                accelerator: 0.25,
                brake: f64::NAN,
            });
            let mut odom = Odometry {
                header: header.clone(),
                child_frame_id: frame.repeat(2),
                ..Odometry::default()
            };
            odom.pose.position = Vector3 {
                x: 1.0,
                y: 2.0,
                z: 3.0,
            };
            odom.pose.covariance.0[35] = 7.0;
            odom.twist.angular.z = -4.0;
            odom.twist.covariance.0[0] = 5.0;
            same(&odom);
            for cells in [0, 1, 3, 96] {
                same(&BatteryState {
                    header: header.clone(),
                    voltage: 350.5,
                    temperature: f32::NAN,
                    percentage: 0.5,
                    power_supply_status: 2,
                    present: true,
                    cell_voltage: vec![3.6; cells],
                    cell_temperature: vec![f32::NAN; cells],
                    location: frame.into(),
                    serial_number: "sn".into(),
                    ..BatteryState::default()
                });
            }
            same(&VehicleState {
                header: header.clone(),
                step: u64::MAX - 1,
                speed_mps: 12.5,
                range_estimate_km: 99.0,
                limit_motor_rpm: true,
                command_timed_out: true,
                rejected_commands: 3,
                clamped_commands: 4,
                ..VehicleState::default()
            });
        }
    }
}
