//! Opening and closing a unit's source: the simulated unit (its own error model when several
//! are calibrated together) or a serial port's reader, checked before it starts.

use super::{Link, Session};
use crate::calib::sim::thermal::{Chamber, ChamberSpec, ThermalTruth};
use crate::calib::sim::{SimConfig, SimImu, Truth};
use crate::gui::state::errors::OpenError;
use crate::gui::state::settings::Settings;
use crate::gui::state::source::Source;
use crate::io::livesim::LiveSim;
use crate::io::reader::{Reader, ReaderConfig};
use std::time::Instant;

impl Session {
    /// Open the source the settings describe. The simulated unit starts streaming at once.
    pub fn open(&mut self, settings: &Settings) -> Result<(), OpenError> {
        let (source, name) = if settings.use_sim {
            let rate_hz = crate::gui::state::dynamic::sim_rate_hz(settings);
            // With a magnetometer: the free plan fits it; the others leave it.
            let config = SimConfig {
                rate_hz,
                mag: Some(crate::gui::state::free_mag::sim_mag()),
                ..SimConfig::default()
            };
            // In a temperature chamber at room temperature: the same readings until it is set.
            let spec = ChamberSpec {
                sensor_noise_c: 0.0,
                ..ChamberSpec::default()
            };
            // Each simulated unit its own error model and noise (its seed), on the one fixture.
            let seed = self.unit.seed;
            let imu = SimImu::new(config, Truth::random(seed), seed)
                .with_thermal(Chamber::new(spec, 25.0), ThermalTruth::random(seed))
                .with_dynamics(crate::gui::state::dynamic::sim_dynamics());
            let sim = LiveSim::start(imu, self.speed, self.pacing).map_err(OpenError::Simulator)?;
            self.connection = format!("simulated IMU, {rate_hz} Hz");
            (Source::Sim(sim), "simulated IMU".to_string())
        } else {
            let port = settings.port.trim();
            if port.is_empty() {
                return Err(OpenError::NoPort);
            }
            let protocol = settings.protocol()?;
            // One sentence on what the path is, before a reader starts on it.
            if let Some(reason) = not_a_port(port) {
                return Err(OpenError::Port {
                    port: port.to_string(),
                    reason,
                });
            }
            self.connection = format!(
                "{port} at {} baud, {}",
                settings.baud,
                settings.protocol.name()
            );
            let reader =
                Reader::spawn(ReaderConfig::new(port, settings.baud, protocol)).map_err(|e| {
                    OpenError::Port {
                        port: port.to_string(),
                        reason: e.to_string(),
                    }
                })?;
            (Source::Serial(reader), port.to_string())
        };
        self.source = Some(source);
        self.link = Some(Link {
            name,
            opened: Instant::now(),
            status: None,
            start: self.samples.len(),
            shift_s: None,
        });
        let connection = self.connection.clone();
        self.say(format!("connected: {connection}"));
        Ok(())
    }

    /// Close the source. Without `keep`, everything captured goes too.
    pub fn close(&mut self, keep: bool) {
        if let Some(Source::Serial(r)) = self.source.take() {
            r.stop();
        }
        self.link = None;
        self.table_auto = false;
        self.close_table("the unit disconnected");
        if keep {
            // The next source's samples must not be glued onto a hold of this one.
            self.interrupt();
            self.say(format!(
                "disconnected: {} samples and {} captures kept",
                self.samples.len(),
                self.tracker.captured.len()
            ));
        } else {
            let had = self.tracker.captured.len();
            let plan = self.plan.clone();
            self.restart_capture(plan);
            self.capture_started = false;
            self.noise = None;
            self.say(if had == 0 {
                "disconnected".into()
            } else {
                "disconnected: the captures were discarded".into()
            });
        }
        self.connection = "not connected".into();
    }
}

/// Why `port` cannot be a serial port, in words with what to do (`None`: it may be one).
fn not_a_port(port: &str) -> Option<String> {
    use std::os::unix::fs::FileTypeExt;
    match std::fs::metadata(port) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Some(
            "no such device: plug the unit in (it appears as /dev/ttyUSB0 or /dev/ttyACM0), or \
             type the path the system gave it"
                .into(),
        ),
        Err(e) => Some(format!(
            "cannot be opened ({e}): check its permissions (the dialout group)"
        )),
        Ok(m) if m.file_type().is_char_device() => None,
        Ok(m) if m.is_dir() => Some("is a folder, not a serial port: type the port's path".into()),
        Ok(m) if m.is_file() => Some(
            "is a file, not a serial port: a recording is fitted with memscal fit, or read on \
             the Noise page; type the unit's port here"
                .into(),
        ),
        // A FIFO or socket (a test's pseudo-device): let the reader try.
        Ok(_) => None,
    }
}
