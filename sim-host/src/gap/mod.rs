//! Sim-to-real gap diagnosis: where a recorded flight departs from the model, which
//! unmodelled effect explains it, and how far the gap shrinks once it is added.
pub mod fit;
pub mod predict;

/// A sensor stream of a flight log: its channels share sample times.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Stream {
    Accel,
    Gyro,
    Mag,
    Baro,
}

impl Stream {
    pub const ALL: [Stream; 4] = [Stream::Accel, Stream::Gyro, Stream::Mag, Stream::Baro];

    /// The stream's name as logs and reports spell it.
    pub fn name(self) -> &'static str {
        match self {
            Stream::Accel => "accel",
            Stream::Gyro => "gyro",
            Stream::Mag => "mag",
            Stream::Baro => "baro",
        }
    }

    /// Its log columns.
    pub fn channels(self) -> &'static [&'static str] {
        match self {
            Stream::Accel => &["ax_mps2", "ay_mps2", "az_mps2"],
            Stream::Gyro => &["gx_radps", "gy_radps", "gz_radps"],
            Stream::Mag => &["mx_ut", "my_ut", "mz_ut"],
            Stream::Baro => &["p_pa"],
        }
    }
}
