//! Views of a flight: the live dashboard of a HIL run (`run --dashboard`, `demo --dashboard`),
//! the same page for a recorded or simulated flight (`view FILE`), and the plot report
//! (`report FILE --out-dir DIR`). docs/views.md describes them.
//!
//! Everything here is on the I/O side. A live run's data come from the records the physics
//! thread already hands to the log task ([`crate::hil::session::RunRecord`]); the dashboard's
//! tap turns them into display [`Point`]s on the tokio side, decimated, and broadcasts them.
pub mod dashboard;
pub mod plot;
pub mod report;
pub mod table;

use crate::hil::session::RunRecord;
use crate::model::frames;
use crate::model::sim::Record;
use nalgebra::{Matrix3, Quaternion, Vector3};
use serde::Serialize;

/// One display sample: what the page and the report show at a time. f32 where a display
/// needs no more (the JSON stays short); `None` where the source has no such value.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Point {
    /// Time since the run's start (ignition), s.
    pub t: f64,
    /// Position relative to the first sample: north, east, up, m (local tangent plane).
    pub neu: [f32; 3],
    /// Geodetic altitude above MSL, m.
    pub alt: f32,
    /// Speed relative to the Earth, m/s; Mach; dynamic pressure, Pa.
    pub speed: f32,
    pub mach: f32,
    pub qbar: f32,
    /// Thrust, N; mass, kg.
    pub thrust: f32,
    pub mass: f32,
    /// Yaw, pitch, roll against the thesis' EG frame at the site (eq. 3.16-3.18), deg.
    pub eg: [f32; 3],
    /// Body-to-NED attitude quaternion (scalar first), for the 3D rocket.
    pub q_ned: [f32; 4],
    /// Fin deflections A-D as flown (after the actuators), deg.
    pub fin: [f32; 4],
    /// The board's command in force, A-D, deg (HIL only; None before the first).
    pub cmd: Option<[f32; 4]>,
    /// The board's status flags of that command (`protocol::status`).
    pub flags: Option<u8>,
    /// Air temperature K, static pressure Pa, density kg/m^3 at the vehicle.
    pub atm: [f32; 3],
    /// Sensor values as sent to the board (None when that sensor had no fresh sample):
    /// accelerometer m/s^2, gyro rad/s, magnetometer uT, barometer Pa (body axes).
    pub acc: Option<[f32; 3]>,
    pub gyr: Option<[f32; 3]>,
    pub mag: Option<[f32; 3]>,
    pub baro: Option<f32>,
    /// The truth the sensors measure: specific force m/s^2, inertial body rates rad/s,
    /// static pressure Pa.
    pub acc_t: [f32; 3],
    pub gyr_t: [f32; 3],
    pub baro_t: f32,
    /// Lateness of the physics tick of this frame, us (realtime HIL only).
    pub late_us: Option<f32>,
    /// Flight mode: 0 rail, 1 free, 2 landed.
    pub mode: u8,
}

/// The site the local positions are measured from (the first sample's position).
#[derive(Clone, Copy, Debug)]
pub struct Origin {
    pub r_ecf_m: Vector3<f64>,
    pub dcm_ecf_to_ned: Matrix3<f64>,
}

impl Origin {
    pub fn new(r_ecf_m: Vector3<f64>, lat_deg: f64, lon_deg: f64) -> Self {
        Origin {
            r_ecf_m,
            dcm_ecf_to_ned: frames::dcm_ecf_to_ned(lat_deg.to_radians(), lon_deg.to_radians()),
        }
    }

    /// North, east, up of `r_ecf_m` in the tangent plane at the origin.
    pub fn neu_m(&self, r_ecf_m: &Vector3<f64>) -> [f64; 3] {
        let ned = self.dcm_ecf_to_ned * (r_ecf_m - self.r_ecf_m);
        [ned.x, ned.y, -ned.z]
    }
}

/// Body-to-NED quaternion from the body-to-ECI quaternion and the position in ECI and ECF
/// (their difference in longitude is the Earth's rotation angle, eq. 3.1, so a log needs no
/// planet settings) at the vehicle's geodetic latitude and longitude.
pub fn q_b_to_ned(
    q_b_to_eci: &Quaternion<f64>,
    r_eci_m: &Vector3<f64>,
    r_ecf_m: &Vector3<f64>,
    lat_deg: f64,
    lon_deg: f64,
) -> [f64; 4] {
    let earth_angle_rad = r_eci_m.y.atan2(r_eci_m.x) - r_ecf_m.y.atan2(r_ecf_m.x);
    let c = frames::dcm_ecf_to_ned(lat_deg.to_radians(), lon_deg.to_radians())
        * frames::dcm_eci_to_ecf(earth_angle_rad)
        * frames::dcm_b_to_ref_from_quat(q_b_to_eci);
    let q = frames::quat_from_dcm_b_to_ref(&c);
    [q.w, q.i, q.j, q.k]
}

fn f3(v: [f64; 3]) -> [f32; 3] {
    v.map(|x| x as f32)
}

fn mode_code(m: crate::model::dynamics::Mode) -> u8 {
    match m {
        crate::model::dynamics::Mode::Rail => 0,
        crate::model::dynamics::Mode::Free => 1,
        crate::model::dynamics::Mode::Landed => 2,
    }
}

impl Point {
    /// A flight record (no sensors, no board).
    pub fn of_record(r: &Record, origin: &Origin) -> Point {
        let l = &r.loads;
        let v = |x: Vector3<f64>| [x.x, x.y, x.z];
        Point {
            t: r.t_s,
            neu: f3(origin.neu_m(&r.r_ecf_m)),
            alt: r.alt_m as f32,
            speed: r.v_ned_mps.norm() as f32,
            mach: l.mach as f32,
            qbar: l.qbar_pa as f32,
            thrust: l.thrust_n as f32,
            mass: l.mass_kg as f32,
            eg: f3(r.euler_eg_deg),
            q_ned: q_b_to_ned(&r.q_b_to_eci, &r.r_eci_m, &r.r_ecf_m, r.lat_deg, r.lon_deg)
                .map(|x| x as f32),
            fin: r.fin_deg.map(|x| x as f32),
            cmd: None,
            flags: None,
            atm: [
                l.temperature_k as f32,
                l.pressure_pa as f32,
                l.density_kgpm3 as f32,
            ],
            acc: None,
            gyr: None,
            mag: None,
            baro: None,
            acc_t: f3(v(l.specific_force_b_mps2)),
            gyr_t: f3(v(r.omega_b_radps)),
            baro_t: l.pressure_pa as f32,
            late_us: None,
            mode: mode_code(r.mode),
        }
    }

    /// A HIL run record: the flight's truth, the sensors as sent (and their truth at the
    /// IMU), the board's command in force.
    pub fn of_run_record(r: &RunRecord, origin: &Origin, realtime: bool) -> Point {
        let mut p = Point::of_record(&r.truth, origin);
        let s = &r.sample;
        p.t = s.t_s;
        p.acc = s.accel_mps2.map(f3);
        p.gyr = s.gyro_radps.map(f3);
        p.mag = s.mag_ut.map(f3);
        p.baro = s.pressure_pa.map(|x| x as f32);
        p.acc_t = f3(s.truth.accel_mps2);
        p.gyr_t = f3(s.truth.gyro_radps);
        p.baro_t = s.truth.pressure_pa as f32;
        p.cmd = r.cmd.map(|c| c.fin_rad.map(|x| x.to_degrees()));
        p.flags = r.cmd.map(|c| c.flags);
        p.late_us = realtime.then_some(r.lateness_us as f32);
        p
    }
}

/// A flight event seen in the samples (at sample resolution).
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Event {
    pub t: f64,
    pub name: String,
}

/// Finds flight and board events in a stream of points: liftoff (first motion), rail exit,
/// burnout (thrust ends), apogee (highest point), impact (landed), and from the board's flags
/// the launch detection, closed loop and failsafe (entered and left).
#[derive(Clone, Debug, Default)]
pub struct EventDetector {
    prev: Option<(f64, f32, u8, f32, u8)>,
    seen_thrust: bool,
    burnout: bool,
    liftoff: bool,
    apogee: bool,
}

/// The status bits (`protocol::status`) the detector reports, with their names when set
/// and cleared.
const FLAG_EVENTS: [(u8, &str, Option<&str>); 3] = [
    (
        protocol::status::LAUNCHED,
        "board: launch detected",
        Some("board: launch flag cleared"),
    ),
    (
        protocol::status::CLOSED_LOOP,
        "board: closed loop",
        Some("board: open loop"),
    ),
    (
        protocol::status::FAILSAFE,
        "board: FAILSAFE (fins neutral)",
        Some("board: failsafe cleared"),
    ),
];

impl EventDetector {
    /// Events at `p` given the points before it.
    pub fn push(&mut self, p: &Point) -> Vec<Event> {
        let mut out = Vec::new();
        let mut ev = |t: f64, name: &str| {
            out.push(Event {
                t,
                name: name.to_string(),
            })
        };
        let flags = p.flags.unwrap_or(0);
        if !self.liftoff && p.speed > 0.1 && p.mode != 2 {
            self.liftoff = true;
            ev(p.t, "liftoff");
        }
        if p.thrust > 1e-3 {
            self.seen_thrust = true;
        } else if self.seen_thrust && !self.burnout {
            self.burnout = true;
            ev(p.t, "burnout");
        }
        if let Some((t0, up0, mode0, _, flags0)) = self.prev {
            if mode0 == 0 && p.mode == 1 {
                ev(p.t, "rail exit");
            }
            if !self.apogee && p.mode == 1 && p.neu[2] < up0 && self.liftoff {
                self.apogee = true;
                ev(t0, "apogee");
            }
            if mode0 != 2 && p.mode == 2 {
                ev(p.t, "impact");
            }
            for (bit, on, off) in FLAG_EVENTS {
                if flags & bit != 0 && flags0 & bit == 0 {
                    ev(p.t, on);
                } else if flags & bit == 0 && flags0 & bit != 0 {
                    if let Some(off) = off {
                        ev(p.t, off);
                    }
                }
            }
        } else {
            for (bit, on, _) in FLAG_EVENTS {
                if flags & bit != 0 {
                    ev(p.t, on);
                }
            }
        }
        self.prev = Some((p.t, p.neu[2], p.mode, p.thrust, flags));
        out
    }
}

/// Keeps one point per `interval_s` of flight time (the first at or after each multiple),
/// so a history's size depends on the flight's length, not on the frame rate.
#[derive(Clone, Debug)]
pub struct Decimator {
    interval_s: f64,
    next_t: f64,
}

impl Decimator {
    pub fn new(interval_s: f64) -> Self {
        Decimator {
            interval_s,
            next_t: f64::NEG_INFINITY,
        }
    }

    /// Whether the sample at `t` is kept.
    pub fn keep(&mut self, t: f64) -> bool {
        if t + 1e-9 < self.next_t {
            return false;
        }
        self.next_t = if self.next_t.is_finite() {
            let k = ((t + 1e-9 - self.next_t) / self.interval_s).floor() + 1.0;
            self.next_t + k * self.interval_s
        } else {
            t + self.interval_s
        };
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::sim::{fly, FlyOptions, Until};

    fn flight_points() -> Vec<Point> {
        let (flight, _) = crate::cli::simulate::build_flight("elektron-1", None).unwrap();
        let mut pts = Vec::new();
        let mut origin = None;
        let opts = FlyOptions {
            until: Until::Impact,
            output_interval_s: 0.01,
            ..Default::default()
        };
        fly(flight, &opts, &mut |_| Default::default(), &mut |r| {
            let o = *origin.get_or_insert_with(|| Origin::new(r.r_ecf_m, r.lat_deg, r.lon_deg));
            pts.push(Point::of_record(r, &o));
        });
        pts
    }

    #[test]
    fn a_vertical_rocket_on_the_pad_points_its_nose_up_in_ned() {
        let pts = flight_points();
        let q = pts[0].q_ned.map(f64::from);
        let c = frames::dcm_b_to_ref_from_quat(&Quaternion::new(q[0], q[1], q[2], q[3]));
        // Body x (the nose) along NED -z (up).
        let nose_ned = c * Vector3::x();
        assert!(nose_ned.z < -0.999, "nose in NED: {nose_ned:?}");
        assert_eq!(pts[0].neu, [0.0, 0.0, 0.0]);
        let apogee = pts.iter().map(|p| p.neu[2]).fold(f32::MIN, f32::max);
        // docs/elektron-1.md: apogee 148 m above the site.
        assert!((apogee - 148.0).abs() < 5.0, "apogee {apogee}");
    }

    #[test]
    fn events_of_a_flight_in_order() {
        let mut d = EventDetector::default();
        let names: Vec<String> = flight_points()
            .iter()
            .flat_map(|p| d.push(p))
            .map(|e| e.name)
            .collect();
        assert_eq!(
            names,
            ["liftoff", "rail exit", "burnout", "apogee", "impact"],
            "{names:?}"
        );
    }

    #[test]
    fn board_flags_give_events_when_set_and_cleared() {
        let mut d = EventDetector::default();
        let pts = flight_points();
        let mut p = pts[0].clone();
        let mut names = Vec::new();
        for (t, f) in [(0.0, 0u8), (0.1, 1), (0.2, 1 | 4), (0.3, 1 | 2), (0.4, 1)] {
            p.t = t;
            p.flags = Some(f);
            names.extend(
                d.push(&p)
                    .into_iter()
                    .map(|e| format!("{:.1} {}", e.t, e.name)),
            );
        }
        assert_eq!(
            names,
            [
                "0.1 board: launch detected",
                "0.2 board: closed loop",
                "0.3 board: open loop",
                "0.3 board: FAILSAFE (fins neutral)",
                "0.4 board: failsafe cleared"
            ]
        );
    }

    #[test]
    fn decimator_keeps_one_point_per_interval() {
        let mut d = Decimator::new(0.02);
        let kept: Vec<u32> = (0..100u32).filter(|&k| d.keep(k as f64 * 0.002)).collect();
        assert_eq!(kept.len(), 10);
        assert_eq!(kept[..3], [0, 10, 20]);
        // A gap longer than the interval keeps the next sample and realigns.
        assert!(d.keep(1.0));
        assert!(!d.keep(1.01));
        assert!(d.keep(1.02));
    }
}
