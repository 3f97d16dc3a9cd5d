//! The measured bench tests, read in their published formats and converted to SI once,
//! on load.
//!
//! Two data sets (see `shared/data/README.md`):
//! - `utfsm-mr-damper/`: an MR damper (M. Quiroz 2022, repository
//!   DanielMaurelE/vRTHS_AMBC_MRdamper, MIT licence): gzip text sinusoids with time [s],
//!   displacement [mm], velocity [mm/s], force [N]; one raw acquisition in volts; a MATLAB 5
//!   earthquake record.
//! - `arts-friction-damper/`: a banded rotary friction damper (ARTS Lab, repository
//!   ARTS-Laboratory/Dataset-Friction-Damper-with-Backlash, CC BY-SA 4.0): gzip CSV with
//!   time [s], displacement [in], friction force [kip], velocity [in/s] and the actuators'
//!   forces [lb] (dataset 4 also their positions [in]).
//!
//! Every error names the file and the line (or byte offset) at fault.

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};

use crate::error::{IdentError, Result};
use crate::mat;

/// Metres per millimetre.
pub const M_PER_MM: f64 = 1e-3;
/// Metres per inch (exact).
pub const M_PER_IN: f64 = 0.0254;
/// Newtons per pound-force (exact by the definition of the pound and g0).
pub const N_PER_LBF: f64 = 4.448_221_615_260_5;
/// Newtons per kip (1000 lbf).
pub const N_PER_KIP: f64 = 1000.0 * N_PER_LBF;
/// The raw UTFSM acquisition's force calibration [N/V] (the publishers' factor).
pub const RAW_FORCE_N_PER_V: f64 = 980.665;
/// The raw UTFSM acquisition's displacement calibration [m/V] (10 mm/V).
pub const RAW_DISPLACEMENT_M_PER_V: f64 = 10.0 * M_PER_MM;
/// Sampling interval of the UTFSM earthquake record [s] (1 kHz, per the data README).
pub const EARTHQUAKE_SAMPLE_S: f64 = 1e-3;
/// Coil currents of the UTFSM earthquake record's force columns, in column order [A].
pub const EARTHQUAKE_CURRENTS_A: [f64; 5] = [0.2, 0.4, 0.6, 0.8, 1.0];
/// Band tension of the ARTS earthquake tests [lb]: the repository's data README says the
/// six earthquake tests of dataset 2 ran "under 36 lb band tension" (index.csv does not
/// record it).
pub const ARTS_EARTHQUAKE_TENSION_LB: f64 = 36.0;
/// Warm-up discarded at the start of a non-periodic record [s]. A sinusoid discards one
/// period instead (see [`Test::warmup_s`]).
pub const RECORD_WARMUP_S: f64 = 2.0;

/// Which damper a test belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Family {
    /// The magnetorheological damper.
    Mrd,
    /// The friction damper.
    Fd,
}

/// The known input that sets the damper's strength during a test.
#[derive(Debug, Clone, PartialEq)]
pub enum Drive {
    /// Constant coil current [A].
    CurrentA(f64),
    /// Constant band tension [N] (the FD's analogue of the paper's actuator pressure).
    TensionN(f64),
    /// Not known well enough to drive a model; the reason says why.
    Unknown(String),
}

/// What moved the damper.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Excitation {
    /// A displacement-controlled sinusoid with its nominal amplitude and frequency.
    Sinusoid {
        /// Nominal amplitude [m].
        amplitude_m: f64,
        /// Nominal frequency [Hz].
        frequency_hz: f64,
    },
    /// A non-periodic displacement record (an earthquake, a semi-active profile).
    Record,
}

/// Where the velocity that drives the model comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VelocitySource {
    /// The published velocity column as it is.
    Column,
    /// The published column is the backward difference of the displacement column, half a
    /// sample late; it is re-centred to the central difference (v_k + v_(k+1))/2.
    ColumnRecentred,
    /// Derived from the displacement by central differences (no usable column).
    FromDisplacement,
}

impl VelocitySource {
    /// A short description for reports.
    pub fn describe(self) -> &'static str {
        match self {
            VelocitySource::Column => "velocity column",
            VelocitySource::ColumnRecentred => "velocity column re-centred to central differences",
            VelocitySource::FromDisplacement => "velocity from displacement (central differences)",
        }
    }
}

/// One bench test in SI units.
#[derive(Debug, Clone)]
pub struct Test {
    /// Name (the file stem, or the stem with the current for the earthquake columns).
    pub name: String,
    /// The file it came from.
    pub file: PathBuf,
    /// Which damper.
    pub family: Family,
    /// Data set label (`utfsm-sinusoidal`, `utfsm-raw`, `utfsm-earthquake`, `arts-2`, ...).
    pub dataset: String,
    /// What moved the damper.
    pub excitation: Excitation,
    /// The known strength input.
    pub drive: Drive,
    /// Sample times [s].
    pub time_s: Vec<f64>,
    /// Stroke [m].
    pub displacement_m: Vec<f64>,
    /// Stroke velocity [m/s] (see [`Test::velocity_source`]).
    pub velocity_m_s: Vec<f64>,
    /// Measured damper force [N].
    pub force_n: Vec<f64>,
    /// Where the velocity comes from.
    pub velocity_source: VelocitySource,
    /// The publisher's smoothing of the force column: a moving average over this many
    /// samples (1: none). A model's force is passed through the same filter
    /// ([`Test::as_measured`]) before it is compared with the measured one, so that a
    /// sharp feature the filter blunted in the data is not counted as model error.
    pub force_smoothing_samples: usize,
    /// A drive input that varies in time (one value per sample), in place of the constant
    /// one of [`Test::drive`].
    pub drive_trace: Option<DriveTrace>,
}

/// A time-varying drive input of a test.
#[derive(Debug, Clone, PartialEq)]
pub struct DriveTrace {
    /// What it is.
    pub quantity: DriveQuantity,
    /// One value per sample [A or Pa].
    pub values: Vec<f64>,
    /// Whether it is the drive's command (the drive's dynamics then run from it) or its
    /// measured output (imposed as it is).
    pub commanded: bool,
}

/// The physical quantity of a drive input.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum DriveQuantity {
    /// MRD coil current [A].
    Current,
    /// FD actuator pressure [Pa].
    Pressure,
}

impl Test {
    /// A modelled force trace (samples `0..f.len()`) as the publisher's instrument chain
    /// would have recorded it: the centred moving average of
    /// [`Test::force_smoothing_samples`] samples, the window shortened symmetrically at the
    /// ends. A centred filter is right whether the publisher's was centred or trailing,
    /// because their delay is then in the displacement column too and the model follows it.
    pub fn as_measured(&self, f: &[f64]) -> Vec<f64> {
        centred_moving_average(f, self.force_smoothing_samples)
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.time_s.len()
    }

    /// Whether the test holds no sample.
    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }

    /// Duration from the first to the last sample [s].
    pub fn duration_s(&self) -> f64 {
        match (self.time_s.first(), self.time_s.last()) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        }
    }

    /// The coil current, for an MRD test at constant current [A].
    pub fn current_a(&self) -> Option<f64> {
        match self.drive {
            Drive::CurrentA(i) => Some(i),
            _ => None,
        }
    }

    /// The time-varying coil current and whether it is the command.
    pub fn current_trace(&self) -> Option<(&[f64], bool)> {
        match &self.drive_trace {
            Some(d) if d.quantity == DriveQuantity::Current => Some((&d.values, d.commanded)),
            _ => None,
        }
    }

    /// The time-varying actuator pressure and whether it is the command.
    pub fn pressure_trace(&self) -> Option<(&[f64], bool)> {
        match &self.drive_trace {
            Some(d) if d.quantity == DriveQuantity::Pressure => Some((&d.values, d.commanded)),
            _ => None,
        }
    }

    /// The band tension, for an FD test at constant tension [N].
    pub fn tension_n(&self) -> Option<f64> {
        match self.drive {
            Drive::TensionN(t) => Some(t),
            _ => None,
        }
    }

    /// Whether a model can be driven from this test (its strength input is known).
    pub fn usable(&self) -> bool {
        !matches!(self.drive, Drive::Unknown(_))
    }

    /// The warm-up discarded before any residual counts [s]: one nominal period for a
    /// sinusoid, [`RECORD_WARMUP_S`] for a record. The Bouc-Wen state starts at z = 0 at
    /// the first sample, which is not the state of a damper already cycling; one full
    /// cycle (at least 4 amplitudes of stroke, many pre-yield strokes) lets z forget it.
    pub fn warmup_s(&self) -> f64 {
        match self.excitation {
            Excitation::Sinusoid { frequency_hz, .. } => 1.0 / frequency_hz,
            Excitation::Record => RECORD_WARMUP_S,
        }
    }

    /// Index of the first sample after the warm-up.
    pub fn warmup_samples(&self) -> usize {
        let Some(&t0) = self.time_s.first() else {
            return 0;
        };
        let w = self.warmup_s();
        self.time_s.partition_point(|&t| t - t0 < w)
    }

    /// Number of nominal cycles in the samples `from..` (None for a record).
    pub fn cycles_from(&self, from: usize) -> Option<f64> {
        match self.excitation {
            Excitation::Sinusoid { frequency_hz, .. } => {
                let (a, b) = (self.time_s.get(from)?, self.time_s.last()?);
                Some((b - a) * frequency_hz)
            }
            Excitation::Record => None,
        }
    }

    /// A one-line description of the conditions.
    pub fn conditions(&self) -> String {
        let drive = match &self.drive {
            Drive::CurrentA(i) => format!("{i} A"),
            Drive::TensionN(t) => format!("{:.0} lb tension", t / N_PER_LBF),
            Drive::Unknown(why) => format!("not usable: {why}"),
        };
        let exc = match self.excitation {
            Excitation::Sinusoid {
                amplitude_m,
                frequency_hz,
            } => match self.family {
                Family::Mrd => format!("{:.0} mm, {frequency_hz} Hz", amplitude_m / M_PER_MM),
                Family::Fd => format!("{:.2} in, {frequency_hz} Hz", amplitude_m / M_PER_IN),
            },
            Excitation::Record => "record".to_string(),
        };
        format!("{exc}, {drive}")
    }
}

/// Reads a text file, gunzipping it when it starts with the gzip magic, as lines (without
/// their line ends). A cut gzip stream is reported as truncated after the last whole line.
pub fn read_lines(path: &Path) -> Result<Vec<String>> {
    let file = std::fs::File::open(path).map_err(|source| IdentError::Io {
        file: path.to_path_buf(),
        source,
    })?;
    let mut raw = BufReader::new(file);
    let gzip = {
        let head = raw.fill_buf().map_err(|source| IdentError::Io {
            file: path.to_path_buf(),
            source,
        })?;
        head.starts_with(&[0x1f, 0x8b])
    };
    let reader: Box<dyn BufRead> = if gzip {
        Box::new(BufReader::new(flate2::bufread::GzDecoder::new(raw)))
    } else {
        Box::new(raw)
    };
    let mut lines = Vec::new();
    let mut bytes = Vec::new();
    let mut reader = reader;
    loop {
        bytes.clear();
        match reader.read_until(b'\n', &mut bytes) {
            Ok(0) => break,
            Ok(_) => {
                let line = std::str::from_utf8(&bytes).map_err(|_| IdentError::Malformed {
                    file: path.to_path_buf(),
                    line: lines.len() + 1,
                    message: "not UTF-8 text".into(),
                })?;
                lines.push(line.trim_end_matches(['\n', '\r']).to_string());
            }
            Err(e) => {
                return Err(IdentError::Truncated {
                    file: path.to_path_buf(),
                    line: lines.len(),
                    message: format!("the compressed stream ends early or is corrupt ({e})"),
                });
            }
        }
    }
    Ok(lines)
}

/// Reads a whole binary file, gunzipping it when it starts with the gzip magic.
pub fn read_bytes(path: &Path) -> Result<Vec<u8>> {
    let raw = std::fs::read(path).map_err(|source| IdentError::Io {
        file: path.to_path_buf(),
        source,
    })?;
    if !raw.starts_with(&[0x1f, 0x8b]) {
        return Ok(raw);
    }
    let mut out = Vec::new();
    flate2::read::GzDecoder::new(raw.as_slice())
        .read_to_end(&mut out)
        .map_err(|e| IdentError::Truncated {
            file: path.to_path_buf(),
            line: 0,
            message: format!(
                "the gzip stream ends early or is corrupt after {} bytes ({e})",
                out.len()
            ),
        })?;
    Ok(out)
}

fn malformed(path: &Path, line: usize, message: impl Into<String>) -> IdentError {
    IdentError::Malformed {
        file: path.to_path_buf(),
        line,
        message: message.into(),
    }
}

fn parse_f64(path: &Path, line: usize, field: &str, what: &str) -> Result<f64> {
    let v: f64 = field
        .trim()
        .parse()
        .map_err(|_| malformed(path, line, format!("{what}: `{field}` is not a number")))?;
    if !v.is_finite() {
        return Err(malformed(
            path,
            line,
            format!("{what}: `{field}` is not finite"),
        ));
    }
    Ok(v)
}

/// Checks that the times increase by a constant step (1 % tolerance) and returns it.
fn check_uniform_time(path: &Path, time: &[f64], first_line: usize) -> Result<f64> {
    if time.len() < 3 {
        return Err(IdentError::Truncated {
            file: path.to_path_buf(),
            line: first_line + time.len().saturating_sub(1),
            message: format!("only {} samples", time.len()),
        });
    }
    let dt = time[1] - time[0];
    if dt <= 0.0 {
        return Err(malformed(path, first_line + 1, "time does not increase"));
    }
    for (k, w) in time.windows(2).enumerate() {
        let step = w[1] - w[0];
        if (step - dt).abs() > 0.01 * dt {
            return Err(malformed(
                path,
                first_line + k + 1,
                format!("time step {step} s differs from the first step {dt} s"),
            ));
        }
    }
    Ok(dt)
}

/// Central differences of `x` sampled at `time` (one-sided at the ends).
pub fn central_difference(time: &[f64], x: &[f64]) -> Vec<f64> {
    let n = x.len();
    (0..n)
        .map(|k| {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(n.saturating_sub(1)));
            if b > a {
                (x[b] - x[a]) / (time[b] - time[a])
            } else {
                0.0
            }
        })
        .collect()
}

fn file_stem(path: &Path) -> String {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    for ext in [".txt.gz", ".csv.gz", ".mat.gz", ".txt", ".csv", ".mat"] {
        if let Some(stem) = name.strip_suffix(ext) {
            return stem.to_string();
        }
    }
    name
}

/// A decimal in the UTFSM naming, where `x` is the decimal point (`0x25` is 0.25).
fn utfsm_decimal(text: &str) -> Option<f64> {
    text.replace('x', ".").parse().ok()
}

/// Reads `25mm0x1Hz0x75A` as (25 mm, 0.1 Hz, 0.75 A).
pub fn parse_utfsm_name(name: &str) -> Option<(f64, f64, f64)> {
    let (amp, rest) = name.split_once("mm")?;
    let (freq, rest) = rest.split_once("Hz")?;
    let current = rest.strip_suffix('A')?;
    Some((
        utfsm_decimal(amp)?,
        utfsm_decimal(freq)?,
        utfsm_decimal(current)?,
    ))
}

/// Loads one UTFSM sinusoid (`sinusoidal/*.txt.gz`): four whitespace-separated columns,
/// time [s], displacement [mm], velocity [mm/s], force [N]; the conditions come from the
/// name. The velocity column is the backward difference of the displacement column (it
/// matches it to rounding), so it is re-centred.
pub fn load_utfsm_sinusoid(path: &Path) -> Result<Test> {
    let name = file_stem(path);
    let (amp_mm, freq_hz, current_a) =
        parse_utfsm_name(&name).ok_or_else(|| IdentError::BadName {
            file: path.to_path_buf(),
            name: name.clone(),
            message: "expected <amplitude>mm<frequency>Hz<current>A with x as the decimal point"
                .into(),
        })?;
    let lines = read_lines(path)?;
    let (mut t, mut x, mut v, mut f) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut first_line = 0;
    for (k, line) in lines.iter().enumerate() {
        let no = k + 1;
        if line.trim().is_empty() {
            continue;
        }
        if first_line == 0 {
            first_line = no;
        }
        let fields: Vec<&str> = line.split_whitespace().collect();
        if fields.len() != 4 {
            return Err(malformed(
                path,
                no,
                format!(
                    "expected 4 columns (time, displacement, velocity, force), found {}",
                    fields.len()
                ),
            ));
        }
        t.push(parse_f64(path, no, fields[0], "time [s]")?);
        x.push(parse_f64(path, no, fields[1], "displacement [mm]")? * M_PER_MM);
        v.push(parse_f64(path, no, fields[2], "velocity [mm/s]")? * M_PER_MM);
        f.push(parse_f64(path, no, fields[3], "force [N]")?);
    }
    check_uniform_time(path, &t, first_line.max(1))?;
    // Re-centre: the column at k is (x_k - x_(k-1))/dt, the slope over the interval before
    // t_k; the mean of the slopes either side of t_k is the central difference at t_k.
    let n = v.len();
    let mut recentred: Vec<f64> = (0..n)
        .map(|k| {
            if k + 1 < n {
                0.5 * (v[k] + v[k + 1])
            } else {
                v[k]
            }
        })
        .collect();
    // The publishers smoothed displacement and force over a tenth of a period (data
    // README). On a sinusoid that filter only scales the stroke (by its gain at the test
    // frequency) and delays it: dividing by the gain gives back the stroke the machine
    // imposed, which is what drives the model; its force then goes through the same filter.
    let dt = if t.len() > 1 { t[1] - t[0] } else { 0.0 };
    let window = smoothing_window(freq_hz, dt);
    let gain = moving_average_gain(freq_hz, dt, window);
    for xv in x.iter_mut().chain(recentred.iter_mut()) {
        *xv /= gain;
    }
    Ok(Test {
        name,
        file: path.to_path_buf(),
        family: Family::Mrd,
        dataset: "utfsm-sinusoidal".into(),
        excitation: Excitation::Sinusoid {
            amplitude_m: amp_mm * M_PER_MM,
            frequency_hz: freq_hz,
        },
        drive: Drive::CurrentA(current_a),
        time_s: t,
        displacement_m: x,
        velocity_m_s: recentred,
        force_n: f,
        velocity_source: VelocitySource::ColumnRecentred,
        force_smoothing_samples: window,
        drive_trace: None,
    })
}

/// The moving-average length of the UTFSM earthquake record's force [samples at 1 kHz].
pub const EARTHQUAKE_SMOOTHING_SAMPLES: usize = 300;

/// The UTFSM sinusoids' smoothing window: a tenth of a period at sampling interval `dt_s`
/// [samples], at least 1.
pub fn smoothing_window(frequency_hz: f64, dt_s: f64) -> usize {
    if frequency_hz <= 0.0 || dt_s <= 0.0 {
        return 1;
    }
    ((0.1 / (frequency_hz * dt_s)).round() as usize).max(1)
}

/// The gain of an `n`-sample moving average at `dt_s` on a sinusoid of `frequency_hz`:
/// sin(π f n dt) / (n sin(π f dt)).
pub fn moving_average_gain(frequency_hz: f64, dt_s: f64, n: usize) -> f64 {
    let w = std::f64::consts::PI * frequency_hz * dt_s;
    if n <= 1 || w == 0.0 {
        return 1.0;
    }
    (w * n as f64).sin() / (n as f64 * w.sin())
}

/// The centred moving average of `x` over `n` samples (odd `n` centres on the sample; even
/// `n` takes one more sample after it than before), the window shortened symmetrically
/// near the ends so that the average stays centred.
pub fn centred_moving_average(x: &[f64], n: usize) -> Vec<f64> {
    if n <= 1 || x.is_empty() {
        return x.to_vec();
    }
    let len = x.len();
    let mut prefix = Vec::with_capacity(len + 1);
    prefix.push(0.0);
    let mut acc = 0.0;
    for v in x {
        acc += v;
        prefix.push(acc);
    }
    let before = (n - 1) / 2;
    let after = n - 1 - before;
    (0..len)
        .map(|k| {
            let reach_b = before.min(k);
            let reach_a = after.min(len - 1 - k);
            let (b, a) = if before == after {
                let r = reach_b.min(reach_a);
                (r, r)
            } else {
                (reach_b, reach_a)
            };
            let (lo, hi) = (k - b, k + a + 1);
            (prefix[hi] - prefix[lo]) / (hi - lo) as f64
        })
        .collect()
}

/// Loads the raw UTFSM acquisition (`raw-2mm-5Hz.txt.gz`): `Key: value` header lines with
/// the sampling interval, then `Sample Number, Date/Time, CHANNEL0, CHANNEL1[, Events]`
/// rows in volts. CHANNEL0 is the force (980.665 N/V) and CHANNEL1 the displacement
/// (10 mm/V); the coil current is not documented, so the test cannot drive a model.
pub fn load_utfsm_raw(path: &Path) -> Result<Test> {
    let lines = read_lines(path)?;
    let mut dt = None;
    let mut header_end = None;
    for (k, line) in lines.iter().enumerate() {
        if let Some(rest) = line.trim().strip_prefix("Sampling Interval:") {
            dt = Some(parse_f64(path, k + 1, rest, "sampling interval [s]")?);
        }
        if line.trim_start().starts_with("Sample Number") {
            header_end = Some(k);
            break;
        }
    }
    let header_end = header_end.ok_or_else(|| {
        malformed(
            path,
            lines.len(),
            "no `Sample Number, Date/Time, CHANNEL0, CHANNEL1` header",
        )
    })?;
    let dt = dt.ok_or_else(|| malformed(path, header_end + 1, "no `Sampling Interval:` line"))?;
    if dt <= 0.0 {
        return Err(malformed(
            path,
            header_end,
            "the sampling interval must be > 0",
        ));
    }
    let (mut t, mut x, mut f) = (Vec::new(), Vec::new(), Vec::new());
    for (k, line) in lines.iter().enumerate().skip(header_end + 1) {
        let no = k + 1;
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() < 4 {
            return Err(malformed(
                path,
                no,
                format!(
                    "expected at least 4 comma-separated fields, found {}",
                    fields.len()
                ),
            ));
        }
        t.push(t.len() as f64 * dt);
        f.push(parse_f64(path, no, fields[2], "CHANNEL0 [V]")? * RAW_FORCE_N_PER_V);
        x.push(parse_f64(path, no, fields[3], "CHANNEL1 [V]")? * RAW_DISPLACEMENT_M_PER_V);
    }
    if t.len() < 3 {
        return Err(IdentError::Truncated {
            file: path.to_path_buf(),
            line: lines.len(),
            message: format!("only {} samples", t.len()),
        });
    }
    let v = central_difference(&t, &x);
    Ok(Test {
        name: file_stem(path),
        file: path.to_path_buf(),
        family: Family::Mrd,
        dataset: "utfsm-raw".into(),
        excitation: Excitation::Sinusoid {
            amplitude_m: 2.0 * M_PER_MM,
            frequency_hz: 5.0,
        },
        drive: Drive::Unknown("the raw acquisition's coil current is not documented".into()),
        time_s: t,
        displacement_m: x,
        velocity_m_s: v,
        force_n: f,
        velocity_source: VelocitySource::FromDisplacement,
        force_smoothing_samples: 1,
        drive_trace: None,
    })
}

/// Loads the UTFSM earthquake record (`validation-earthquake.mat.gz`, MATLAB 5): one
/// double matrix of 6 columns, displacement [mm] then the force [N] at 0.2, 0.4, 0.6, 0.8
/// and 1 A, sampled at 1 kHz. Returns one test per current; the velocity is derived.
pub fn load_utfsm_earthquake(path: &Path) -> Result<Vec<Test>> {
    let bytes = read_bytes(path)?;
    let m = mat::read_double_matrix(&bytes, path)?;
    if m.cols != 1 + EARTHQUAKE_CURRENTS_A.len() {
        return Err(IdentError::Binary {
            file: path.to_path_buf(),
            offset: m.offset,
            message: format!(
                "matrix `{}` has {} columns; expected 6 (displacement, force at 0.2 to 1 A)",
                m.name, m.cols
            ),
        });
    }
    if m.rows < 3 {
        return Err(IdentError::Truncated {
            file: path.to_path_buf(),
            line: 0,
            message: format!("matrix `{}` has only {} rows", m.name, m.rows),
        });
    }
    let t: Vec<f64> = (0..m.rows)
        .map(|k| k as f64 * EARTHQUAKE_SAMPLE_S)
        .collect();
    let x: Vec<f64> = m.column(0).iter().map(|d| d * M_PER_MM).collect();
    let v = central_difference(&t, &x);
    let stem = file_stem(path);
    Ok(EARTHQUAKE_CURRENTS_A
        .iter()
        .enumerate()
        .map(|(c, &i)| Test {
            name: format!("{stem}@{i}A"),
            file: path.to_path_buf(),
            family: Family::Mrd,
            dataset: "utfsm-earthquake".into(),
            excitation: Excitation::Record,
            drive: Drive::CurrentA(i),
            time_s: t.clone(),
            displacement_m: x.clone(),
            velocity_m_s: v.clone(),
            force_n: m.column(c + 1).to_vec(),
            velocity_source: VelocitySource::FromDisplacement,
            // "1 kHz, smoothed over 300 samples" (data README); the displacement history
            // is broadband, so it is taken as it is.
            force_smoothing_samples: EARTHQUAKE_SMOOTHING_SAMPLES,
            drive_trace: None,
        })
        .collect())
}

/// The rows of the ARTS `index.csv`: file stem to the number of samples it lists.
pub fn load_arts_index(path: &Path) -> Result<Vec<(String, usize)>> {
    let lines = read_lines(path)?;
    let mut out = Vec::new();
    for (k, line) in lines.iter().enumerate().skip(1) {
        if line.trim().is_empty() {
            continue;
        }
        let mut fields = line.split(',');
        let (Some(name), Some(n)) = (fields.next(), fields.next()) else {
            return Err(malformed(path, k + 1, "expected file,n_samples,..."));
        };
        let n: usize = n
            .trim()
            .parse()
            .map_err(|_| malformed(path, k + 1, format!("n_samples `{n}` is not a count")))?;
        out.push((name.trim().to_string(), n));
    }
    Ok(out)
}

/// Reads an ARTS name (`dataset-3__0.25Hz30lbtension1.5amplitude`, `dataset-2__KocaeliDBE`,
/// `dataset-4__harmonic0.015forward`) as (dataset number, excitation, drive).
pub fn parse_arts_name(name: &str) -> Option<(u32, Excitation, Drive)> {
    let (set, test) = name.split_once("__")?;
    let set: u32 = set.strip_prefix("dataset-")?.parse().ok()?;
    if set == 4 {
        // The semi-active tests: 1 in at 0.5 Hz while an electric actuator varies the
        // band tension; no column records the tension itself.
        return Some((
            set,
            Excitation::Sinusoid {
                amplitude_m: M_PER_IN,
                frequency_hz: 0.5,
            },
            Drive::Unknown(
                "the band tension is varied by the electric actuator and not recorded as a tension"
                    .into(),
            ),
        ));
    }
    if let Some((freq, rest)) = test.split_once("Hz") {
        let (tension, rest) = rest.split_once("lbtension")?;
        let amp = rest.strip_suffix("amplitude")?;
        return Some((
            set,
            Excitation::Sinusoid {
                amplitude_m: amp.parse::<f64>().ok()? * M_PER_IN,
                frequency_hz: freq.parse().ok()?,
            },
            Drive::TensionN(tension.parse::<f64>().ok()? * N_PER_LBF),
        ));
    }
    if test.ends_with("DBE") || test.ends_with("MCE") {
        return Some((
            set,
            Excitation::Record,
            Drive::TensionN(ARTS_EARTHQUAKE_TENSION_LB * N_PER_LBF),
        ));
    }
    None
}

/// Loads one ARTS CSV. The header must name the documented columns; `expected_rows`
/// (from index.csv) detects a file cut at a line boundary. Dataset 4's velocity column is
/// labelled `vel_in_per_s(?)` and does not match the displacement's derivative (its
/// values are about 1e-5 in/s while the stroke moves at inches per second), so its
/// velocity is derived from the displacement.
pub fn load_arts_csv(path: &Path, expected_rows: Option<usize>) -> Result<Test> {
    let name = file_stem(path);
    let (set, excitation, drive) = parse_arts_name(&name).ok_or_else(|| IdentError::BadName {
        file: path.to_path_buf(),
        name: name.clone(),
        message: "expected dataset-N__<f>Hz<T>lbtension<a>amplitude, an earthquake (…DBE/…MCE) or a dataset-4 profile".into(),
    })?;
    let lines = read_lines(path)?;
    let header = lines
        .first()
        .ok_or_else(|| malformed(path, 1, "empty file: no header"))?;
    let columns: Vec<&str> = header.split(',').map(str::trim).collect();
    let expect: &[&str] = if set == 4 {
        &[
            "t_s",
            "disp_in",
            "friction_force_kip",
            "vel_in_per_s(?)",
            "act_pos1_in",
            "act_pos2_in",
            "act_force1_lb",
            "act_force2_lb",
        ]
    } else {
        &[
            "t_s",
            "disp_in",
            "friction_force_kip",
            "vel_in_per_s",
            "act_force1_lb",
            "act_force2_lb",
        ]
    };
    if columns != expect {
        return Err(malformed(
            path,
            1,
            format!("header `{header}`; expected `{}`", expect.join(",")),
        ));
    }
    let (mut t, mut x, mut v, mut f) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (k, line) in lines.iter().enumerate().skip(1) {
        let no = k + 1;
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() != expect.len() {
            return Err(malformed(
                path,
                no,
                format!("expected {} columns, found {}", expect.len(), fields.len()),
            ));
        }
        t.push(parse_f64(path, no, fields[0], "time [s]")?);
        x.push(parse_f64(path, no, fields[1], "displacement [in]")? * M_PER_IN);
        f.push(parse_f64(path, no, fields[2], "friction force [kip]")? * N_PER_KIP);
        v.push(parse_f64(path, no, fields[3], "velocity [in/s]")? * M_PER_IN);
        for (c, field) in fields.iter().enumerate().skip(4) {
            parse_f64(path, no, field, expect[c])?;
        }
    }
    if let Some(n) = expected_rows
        && n != t.len()
    {
        return Err(IdentError::Truncated {
            file: path.to_path_buf(),
            line: lines.len(),
            message: format!("index.csv lists {n} samples, the file holds {}", t.len()),
        });
    }
    check_uniform_time(path, &t, 2)?;
    let (velocity, source) = if set == 4 {
        (central_difference(&t, &x), VelocitySource::FromDisplacement)
    } else {
        (v, VelocitySource::Column)
    };
    Ok(Test {
        name,
        file: path.to_path_buf(),
        family: Family::Fd,
        dataset: format!("arts-{set}"),
        excitation,
        drive,
        time_s: t,
        displacement_m: x,
        velocity_m_s: velocity,
        force_n: f,
        velocity_source: source,
        // The ARTS data are published unsmoothed.
        force_smoothing_samples: 1,
        drive_trace: None,
    })
}

fn sorted_entries(dir: &Path, suffix: &str) -> Result<Vec<PathBuf>> {
    let read = std::fs::read_dir(dir).map_err(|source| IdentError::Io {
        file: dir.to_path_buf(),
        source,
    })?;
    let mut out = Vec::new();
    for entry in read {
        let entry = entry.map_err(|source| IdentError::Io {
            file: dir.to_path_buf(),
            source,
        })?;
        let path = entry.path();
        if path
            .file_name()
            .is_some_and(|n| n.to_string_lossy().ends_with(suffix))
        {
            out.push(path);
        }
    }
    // Sorted by name, so that test order, and with it the fit, is the same everywhere.
    out.sort();
    Ok(out)
}

/// The directory of a data set: `dir` itself if it holds `marker`, else `dir/sub`.
fn dataset_dir(dir: &Path, sub: &str, marker: &str) -> PathBuf {
    if dir.join(marker).exists() {
        dir.to_path_buf()
    } else {
        dir.join(sub)
    }
}

/// Loads every MRD test under `dir` (the data root or `utfsm-mr-damper/` itself): the 30
/// sinusoids, the five earthquake columns and the raw acquisition (which is not usable).
pub fn load_mrd(dir: &Path) -> Result<Vec<Test>> {
    let root = dataset_dir(dir, "utfsm-mr-damper", "sinusoidal");
    let mut tests = Vec::new();
    for path in sorted_entries(&root.join("sinusoidal"), ".txt.gz")? {
        tests.push(load_utfsm_sinusoid(&path)?);
    }
    let eq = root.join("validation-earthquake.mat.gz");
    if eq.exists() {
        tests.extend(load_utfsm_earthquake(&eq)?);
    }
    let raw = root.join("raw-2mm-5Hz.txt.gz");
    if raw.exists() {
        tests.push(load_utfsm_raw(&raw)?);
    }
    Ok(tests)
}

/// Loads every FD test under `dir` (the data root or `arts-friction-damper/` itself),
/// checking each file's length against `index.csv` when it is there.
pub fn load_fd(dir: &Path) -> Result<Vec<Test>> {
    let root = dataset_dir(dir, "arts-friction-damper", "index.csv");
    let index_path = root.join("index.csv");
    let index = if index_path.exists() {
        load_arts_index(&index_path)?
    } else {
        Vec::new()
    };
    let mut tests = Vec::new();
    for path in sorted_entries(&root, ".csv.gz")? {
        let stem = file_stem(&path);
        let rows = index.iter().find(|(n, _)| *n == stem).map(|(_, r)| *r);
        tests.push(load_arts_csv(&path, rows)?);
    }
    Ok(tests)
}

/// Loads the tests of one damper family.
pub fn load_family(family: Family, dir: &Path) -> Result<Vec<Test>> {
    match family {
        Family::Mrd => load_mrd(dir),
        Family::Fd => load_fd(dir),
    }
}
