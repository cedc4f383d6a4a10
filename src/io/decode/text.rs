//! Text lines: `1.0,2.0,…` with CR, LF or CRLF endings; `,` `;` tab or spaces between fields; an
//! optional tag before the numbers (`Raw:`, `IMU,`); an optional header line naming the columns.

use super::config::ConfigError;
use super::units::{AccelUnit, GyroUnit};
use super::{DecodeStats, Decoder, DeviceSample};
use crate::io::limits::{quote, too_long, QUOTE_CHARS};
use crate::io::recording::{MAX_ACCEL_MPS2, MAX_GYRO_RADS};
use nalgebra::Vector3;

/// What a field holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Column {
    /// Accelerometer x, in the configured accelerometer unit.
    Ax,
    /// Accelerometer y.
    Ay,
    /// Accelerometer z.
    Az,
    /// Gyroscope x, in the configured gyroscope unit.
    Gx,
    /// Gyroscope y.
    Gy,
    /// Gyroscope z.
    Gz,
    /// Device time in seconds (`t`, `t_s`), milliseconds (`t_ms`) or microseconds (`t_us`).
    Time {
        /// Ticks per second: 1, 1000 or 1 000 000.
        per_second: u32,
    },
    /// Temperature, °C (`temp`, `temp_c`, `temperature`).
    Temp,
    /// The rate table's rate about its spin axis, °/s (`table`, `table_dps`).
    Table,
    /// Magnetometer x (`mx`, `mag_x`, `xmag`), in the configured unit.
    Mx,
    /// Magnetometer y.
    My,
    /// Magnetometer z.
    Mz,
    /// A field read and ignored (`_`).
    Skip,
}

impl Column {
    /// The column a header name or `--columns` entry stands for; `None` when unknown.
    pub fn from_name(name: &str) -> Option<Column> {
        let n = name.trim().to_ascii_lowercase().replace(['-', ' '], "_");
        Some(match n.as_str() {
            "ax" | "acc_x" | "accx" | "accel_x" | "xacc" => Column::Ax,
            "ay" | "acc_y" | "accy" | "accel_y" | "yacc" => Column::Ay,
            "az" | "acc_z" | "accz" | "accel_z" | "zacc" => Column::Az,
            "gx" | "gyr_x" | "gyro_x" | "gyrx" | "xgyro" => Column::Gx,
            "gy" | "gyr_y" | "gyro_y" | "gyry" | "ygyro" => Column::Gy,
            "gz" | "gyr_z" | "gyro_z" | "gyrz" | "zgyro" => Column::Gz,
            "t" | "t_s" | "time" | "time_s" | "timestamp" => Column::Time { per_second: 1 },
            "t_ms" | "time_ms" => Column::Time { per_second: 1000 },
            "t_us" | "time_us" => Column::Time {
                per_second: 1_000_000,
            },
            "temp" | "temp_c" | "temperature" => Column::Temp,
            "table" | "table_dps" => Column::Table,
            "mx" | "mag_x" | "magx" | "xmag" => Column::Mx,
            "my" | "mag_y" | "magy" | "ymag" => Column::My,
            "mz" | "mag_z" | "magz" | "zmag" => Column::Mz,
            "_" => Column::Skip,
            _ => return None,
        })
    }

    /// Parse `--columns gx,gy,gz,ax,ay,az,t`: every name known, all six channels present.
    pub fn parse_map(spec: &str) -> Result<Vec<Column>, ConfigError> {
        let cols = spec
            .split(',')
            .map(|n| {
                Column::from_name(n).ok_or_else(|| ConfigError::UnknownColumn(n.trim().to_string()))
            })
            .collect::<Result<Vec<_>, _>>()?;
        check_complete(&cols).map(|_| cols)
    }
}

fn check_complete(cols: &[Column]) -> Result<(), ConfigError> {
    let need = [
        Column::Ax,
        Column::Ay,
        Column::Az,
        Column::Gx,
        Column::Gy,
        Column::Gz,
    ];
    let missing: Vec<&'static str> = need
        .iter()
        .zip(["ax", "ay", "az", "gx", "gy", "gz"])
        .filter(|(c, _)| !cols.contains(c))
        .map(|(_, n)| n)
        .collect();
    if missing.is_empty() {
        Ok(())
    } else {
        Err(ConfigError::MissingColumns(missing))
    }
}

/// How the text protocol reads its lines: which field is what, and the units of the readings.
#[derive(Clone, Debug, PartialEq)]
pub struct TextConfig {
    /// `None`: from a header line, else by field count (6: accel, gyro; 7: time first; 8: + temp).
    pub columns: Option<Vec<Column>>,
    /// The unit of the accelerometer fields (m/s² by default).
    pub accel: AccelUnit,
    /// The unit of the gyroscope fields (rad/s by default).
    pub gyro: GyroUnit,
    /// The unit of the magnetometer fields (µT by default; `--mag-unit`).
    pub mag: super::units::MagUnit,
}

impl Default for TextConfig {
    fn default() -> Self {
        TextConfig {
            columns: None,
            accel: AccelUnit::Mps2,
            gyro: GyroUnit::Rads,
            mag: super::units::MagUnit::MicroTesla,
        }
    }
}

/// Decodes text lines into samples; a line that does not parse is counted and quoted.
pub struct TextDecoder {
    config: TextConfig,
    columns: Option<Vec<Column>>,
    partial: Vec<u8>,
    /// Inside a line over the limit: its bytes are dropped up to the next line end.
    discarding: bool,
    /// Non-empty lines seen, for the line numbers of messages.
    lines: u64,
    fields: Vec<f64>,
    stats: DecodeStats,
}

const SEPARATORS: [u8; 4] = [b',', b';', b'\t', b' '];
/// A line longer than this is garbage, not a sample (the limit of every line reader).
const MAX_LINE: usize = crate::io::limits::MAX_LINE_BYTES;

impl TextDecoder {
    /// A decoder for lines laid out as `config` says; with no column map, the first line decides
    /// (a header naming the columns, else the field count).
    pub fn new(config: TextConfig) -> TextDecoder {
        TextDecoder {
            columns: config.columns.clone(),
            config,
            partial: Vec::new(),
            discarding: false,
            lines: 0,
            fields: Vec::with_capacity(16),
            stats: DecodeStats::default(),
        }
    }

    /// The column map in use (given, from the header, or by field count once a line arrived).
    pub fn columns(&self) -> Option<&[Column]> {
        self.columns.as_deref()
    }

    /// Count a malformed line, its number first.
    fn bad(&mut self, why: impl FnOnce() -> String) {
        let n = self.lines;
        self.stats.bad(|| format!("line {n}: {}", why()));
    }

    fn line(&mut self, line: &[u8], out: &mut Vec<DeviceSample>) {
        let line = line.trim_ascii();
        if line.is_empty() {
            return;
        }
        self.lines += 1;
        if line.len() > MAX_LINE {
            return self.bad(|| too_long(&line[..QUOTE_CHARS], line.len() as u64));
        }
        // A tag glued with ':' ("Raw:1,2,3") goes first.
        let body = match line.iter().position(|&b| b == b':') {
            Some(i) if line[0].is_ascii_alphabetic() => &line[i + 1..],
            _ => line,
        };
        let mut parts = body
            .split(|b| SEPARATORS.contains(b))
            .filter(|f| !f.is_empty())
            .peekable();
        // A tag as its own field ("IMU,1,2,3"): dropped when the rest are numbers.
        if let Some(first) = parts.peek() {
            if first[0].is_ascii_alphabetic() && fast_float2::parse::<f64, _>(first).is_err() {
                let names: Vec<&[u8]> = body
                    .split(|b| SEPARATORS.contains(b))
                    .filter(|f| !f.is_empty())
                    .collect();
                if self.try_header(&names) {
                    return;
                }
                parts.next();
            }
        }
        self.fields.clear();
        // With a map given, fields past its end are ignored, numbers or not; a map from the
        // header or the field count wants every line alike.
        let take = self.config.columns.as_ref().map_or(usize::MAX, |c| c.len());
        for f in parts.take(take) {
            match fast_float2::parse::<f64, _>(f) {
                Ok(v) if v.is_finite() => self.fields.push(v),
                _ => return self.bad(|| verbatim(line)),
            }
        }
        let n = self.fields.len();
        let cols = match &self.columns {
            Some(c) => c,
            None => match default_columns(n) {
                Some(c) => self.columns.insert(c),
                None => {
                    return self.bad(|| format!("{} ({n} fields: give --columns)", verbatim(line)))
                }
            },
        };
        if self.fields.len() < cols.len()
            || (self.config.columns.is_none() && self.fields.len() != cols.len())
        {
            let (n, want) = (self.fields.len(), cols.len());
            return self.bad(|| format!("{} ({n} fields, expected {want})", verbatim(line)));
        }
        let mut s = DeviceSample {
            device_time_s: None,
            accel: Vector3::zeros(),
            gyro: Vector3::zeros(),
            temp_c: f64::NAN,
            table_dps: None,
            mag: None,
        };
        let km = self.config.mag.to_ut();
        let (ka, kg) = (self.config.accel.to_si(), self.config.gyro.to_si());
        for (c, &v) in cols.iter().zip(&self.fields) {
            match *c {
                Column::Ax => s.accel.x = v * ka,
                Column::Ay => s.accel.y = v * ka,
                Column::Az => s.accel.z = v * ka,
                Column::Gx => s.gyro.x = v * kg,
                Column::Gy => s.gyro.y = v * kg,
                Column::Gz => s.gyro.z = v * kg,
                Column::Time { per_second } => s.device_time_s = Some(v / per_second as f64),
                Column::Temp => s.temp_c = v,
                Column::Table => s.table_dps = Some(v),
                Column::Mx => s.mag.get_or_insert_with(Vector3::zeros).x = v * km,
                Column::My => s.mag.get_or_insert_with(Vector3::zeros).y = v * km,
                Column::Mz => s.mag.get_or_insert_with(Vector3::zeros).z = v * km,
                Column::Skip => {}
            }
        }
        let in_range = s.accel.iter().all(|v| v.abs() <= MAX_ACCEL_MPS2)
            && s.gyro.iter().all(|v| v.abs() <= MAX_GYRO_RADS);
        if !in_range {
            return self.bad(|| {
                format!(
                    "{} (beyond any sensor's range after unit scaling: |a| ≤ {MAX_ACCEL_MPS2:e} m/s², |ω| ≤ {MAX_GYRO_RADS:e} rad/s)",
                    verbatim(line)
                )
            });
        }
        self.stats.samples += 1;
        out.push(s);
    }

    /// A header line sets the map when none was given; with a map given it is just skipped.
    fn try_header(&mut self, names: &[&[u8]]) -> bool {
        let cols: Vec<Option<Column>> = names
            .iter()
            .map(|n| Column::from_name(&String::from_utf8_lossy(n)))
            .collect();
        let known = cols.iter().filter(|c| c.is_some()).count();
        if known < 6 {
            return false;
        }
        if self.config.columns.is_none() {
            let map: Vec<Column> = cols
                .into_iter()
                .map(|c| c.unwrap_or(Column::Skip))
                .collect();
            if check_complete(&map).is_err() {
                return false;
            }
            self.columns = Some(map);
        }
        true
    }
}

fn default_columns(n: usize) -> Option<Vec<Column>> {
    use Column::*;
    let six = [Ax, Ay, Az, Gx, Gy, Gz];
    let t = Time { per_second: 1 };
    match n {
        6 => Some(six.to_vec()),
        7 => Some([t].into_iter().chain(six).collect()),
        8 => Some([t].into_iter().chain(six).chain([Temp]).collect()),
        _ => None,
    }
}

fn verbatim(line: &[u8]) -> String {
    quote(line)
}

impl Decoder for TextDecoder {
    fn feed(&mut self, mut bytes: &[u8], out: &mut Vec<DeviceSample>) {
        self.stats.bytes += bytes.len() as u64;
        while let Some(i) = bytes.iter().position(|&b| b == b'\n' || b == b'\r') {
            if self.discarding {
                // The end of a line already counted as too long.
                self.discarding = false;
            } else if self.partial.is_empty() {
                self.line(&bytes[..i], out);
            } else {
                let mut line = std::mem::take(&mut self.partial);
                line.extend_from_slice(&bytes[..i]);
                self.line(&line, out);
                line.clear();
                self.partial = line;
            }
            bytes = &bytes[i + 1..];
        }
        if self.discarding {
            return;
        }
        self.partial.extend_from_slice(bytes);
        if self.partial.len() > MAX_LINE {
            // Count it once, drop it, and drop the rest of it as it comes: memory stays bounded.
            self.lines += 1;
            let long = std::mem::take(&mut self.partial);
            self.bad(|| {
                format!(
                    "{} (a line over {MAX_LINE} bytes)",
                    verbatim(&long[..QUOTE_CHARS])
                )
            });
            self.discarding = true;
        }
    }

    fn stats(&self) -> &DecodeStats {
        &self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn decode(cfg: TextConfig, chunks: &[&[u8]]) -> (Vec<DeviceSample>, DecodeStats) {
        let mut d = TextDecoder::new(cfg);
        let mut out = Vec::new();
        for c in chunks {
            d.feed(c, &mut out);
        }
        (out, d.stats().clone())
    }

    #[test]
    fn every_ending_separator_and_tag() {
        let input: &[u8] = b"1,2,3,4,5,6\r\n1;2;3;4;5;6\r1\t2\t3\t4\t5\t6\n1 2  3 4 5 6\nRaw:1,2,3,4,5,6\nIMU,1,2,3,4,5,6\n";
        let (out, stats) = decode(TextConfig::default(), &[input]);
        assert_eq!(out.len(), 6, "{stats:?}");
        for s in &out {
            assert_eq!(s.accel, Vector3::new(1.0, 2.0, 3.0));
            assert_eq!(s.gyro, Vector3::new(4.0, 5.0, 6.0));
        }
        assert_eq!(stats.malformed, 0);
    }

    #[test]
    fn header_and_column_map_and_units() {
        let (out, _) = decode(
            TextConfig::default(),
            &[b"time_ms,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z,extra\n1500,1,2,3,4,5,6,99\n"],
        );
        assert_eq!(out[0].device_time_s, Some(1.5));
        assert_eq!(out[0].accel, Vector3::new(4.0, 5.0, 6.0));
        let cfg = TextConfig {
            columns: Some(Column::parse_map("_,gx,gy,gz,ax,ay,az,t").unwrap()),
            accel: "counts:1000".parse().unwrap(),
            gyro: "dps".parse().unwrap(),
            mag: "mG".parse().unwrap(),
        };
        let (out, _) = decode(cfg, &[b"7,90,0,-90,1000,0,-500,2.5,extra\n"]);
        assert_eq!(out[0].mag, None);
        // The magnetometer's columns, in milligauss: 0.1 µT each.
        let cfg = TextConfig {
            columns: Some(Column::parse_map("t,ax,ay,az,gx,gy,gz,mx,my,mz").unwrap()),
            mag: "mG".parse().unwrap(),
            ..TextConfig::default()
        };
        let (with_mag, _) = decode(cfg, &[b"0,0,0,9.8,0,0,0,200,-100,450\n"]);
        let m = with_mag[0].mag.unwrap();
        assert!((m - Vector3::new(20.0, -10.0, 45.0)).norm() < 1e-12, "{m}");
        let g = crate::calib::plan::STANDARD_GRAVITY;
        assert!((out[0].accel - Vector3::new(g, 0.0, -g / 2.0)).norm() < 1e-12);
        assert!((out[0].gyro.x - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert_eq!(out[0].device_time_s, Some(2.5));
        assert_eq!(
            Column::parse_map("ax,ay,az,gx,gy"),
            Err(ConfigError::MissingColumns(vec!["gz"]))
        );
        let e = Column::parse_map("ax,ay,az,gx,gy,gq").unwrap_err();
        assert_eq!(e, ConfigError::UnknownColumn("gq".into()));
        assert!(e.to_string().contains("'gq'"), "{e}");
    }

    #[test]
    fn split_anywhere_and_garbage_is_counted_not_fatal() {
        let input: &[u8] = b"1,2,3,4,5,6\n\xff\xfe garbage\n1,2,3\n1,2,nan,4,5,6\n7,8,9,10,11,12\n";
        let (whole, stats) = decode(TextConfig::default(), &[input]);
        assert_eq!(whole.len(), 2);
        assert_eq!(stats.malformed, 3);
        assert!(
            stats.examples[1].contains("'1,2,3' (3 fields, expected 6)"),
            "{:?}",
            stats.examples
        );
        for cut in 0..input.len() {
            let (out, st) = decode(TextConfig::default(), &[&input[..cut], &input[cut..]]);
            assert_eq!(format!("{out:?}"), format!("{whole:?}"), "cut at {cut}");
            assert_eq!(st.malformed, 3);
        }
    }

    #[test]
    fn a_long_line_is_one_malformed_line_and_memory_stays_bounded() {
        let mut d = TextDecoder::new(TextConfig::default());
        let mut out = Vec::new();
        d.feed(b"1,2,3,4,5,6\n", &mut out);
        let junk = vec![0u8; 4096];
        for _ in 0..100 {
            d.feed(&junk, &mut out);
            assert!(d.partial.len() <= MAX_LINE + junk.len());
        }
        d.feed(b"\n1,2,3,4,5,6\n", &mut out);
        assert_eq!(out.len(), 2);
        let st = d.stats();
        assert_eq!(st.malformed, 1, "{st:?}");
        assert!(
            st.examples[0].starts_with("line 2: '\\u{0}"),
            "{:?}",
            st.examples
        );
        assert!(st.examples[0].len() < 600, "{}", st.examples[0].len());
    }

    #[test]
    fn a_value_beyond_any_sensor_is_malformed() {
        let (out, st) = decode(TextConfig::default(), &[b"1e308,2,3,4,5,6\n1,2,3,4,5,6\n"]);
        assert_eq!(out.len(), 1);
        assert!(st.examples[0].contains("1e308"), "{:?}", st.examples);
    }

    #[test]
    fn corrupting_any_byte_loses_at_most_the_lines_it_touches() {
        let good: &[u8] = b"1,2,3,4,5,6\n1,2,3,4,5,6\n1,2,3,4,5,6\n1,2,3,4,5,6\n";
        for pos in 0..good.len() {
            for junk in [b'x', b'\n', 0u8, b','] {
                let mut bytes = good.to_vec();
                bytes[pos] = junk;
                let (out, st) = decode(TextConfig::default(), &[&bytes]);
                // The corrupted line and at most its neighbour (a lost newline joins two).
                assert!(
                    out.len() >= 2,
                    "pos {pos} junk {junk}: {} kept, {st:?}",
                    out.len()
                );
                for s in &out {
                    assert!(s.accel.x.is_finite());
                }
            }
        }
    }
}
