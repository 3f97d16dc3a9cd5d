//! The loaders: units, lengths, malformed and truncated files, on small files written here
//! and on the published data in the repository's data/ (a copy of shared/data).

use std::io::Write;
use std::path::{Path, PathBuf};

use dbw_ident::IdentError;
use dbw_ident::data::{
    self, Drive, Excitation, Family, M_PER_IN, N_PER_KIP, N_PER_LBF, VelocitySource,
};

fn gz(path: &Path, text: &str) {
    let file = std::fs::File::create(path).expect("create");
    let mut enc = flate2::write::GzEncoder::new(file, flate2::Compression::default());
    enc.write_all(text.as_bytes()).expect("write");
    enc.finish().expect("finish");
}

fn data_root() -> PathBuf {
    dbw_ident::default_data_dir()
}

#[test]
fn utfsm_sinusoid_is_converted_to_si_and_its_velocity_recentred() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("25mm0x1Hz0x75A.txt.gz");
    // x in mm: 0, 1, 3, 6 at 5 ms; the column is the backward difference in mm/s.
    gz(
        &path,
        "   0.0000000e+00   0.0000000e+00   0.0000000e+00   1.0000000e+01\r\n\
            5.0000000e-03   1.0000000e+00   2.0000000e+02   2.0000000e+01\r\n\
            1.0000000e-02   3.0000000e+00   4.0000000e+02   3.0000000e+01\r\n\
            1.5000000e-02   6.0000000e+00   6.0000000e+02   4.0000000e+01\r\n",
    );
    let t = data::load_utfsm_sinusoid(&path).expect("load");
    assert_eq!(t.len(), 4);
    assert_eq!(t.family, Family::Mrd);
    assert_eq!(t.drive, Drive::CurrentA(0.75));
    match t.excitation {
        Excitation::Sinusoid {
            amplitude_m,
            frequency_hz,
        } => {
            assert!((amplitude_m - 0.025).abs() < 1e-12);
            assert!((frequency_hz - 0.1).abs() < 1e-12);
        }
        Excitation::Record => panic!("a sinusoid was read as a record"),
    }
    // The publishers' moving average over a tenth of a period (0.1 Hz at 5 ms: 200
    // samples) scaled the stroke by its gain at 0.1 Hz; the loader divides it out. The
    // gain here is the mean of the cosine over the window, summed directly.
    let n = 200;
    assert_eq!(t.force_smoothing_samples, n);
    let centre = (n as f64 - 1.0) / 2.0;
    let gain = (0..n)
        .map(|j| (2.0 * std::f64::consts::PI * 0.1 * 0.005 * (j as f64 - centre)).cos())
        .sum::<f64>()
        / n as f64;
    assert!(gain > 0.98 && gain < 0.99, "gain {gain}");
    assert!((t.displacement_m[2] - 0.003 / gain).abs() < 1e-15);
    // The force stays as measured; the model's force is smoothed instead.
    assert!((t.force_n[3] - 40.0).abs() < 1e-12);
    // Re-centred: at sample 1, (0.2 + 0.4)/2 m/s = (x2 − x0)/(2 dt) = 0.3 m/s.
    assert!(
        (t.velocity_m_s[1] - 0.3 / gain).abs() < 1e-12,
        "{:?}",
        t.velocity_m_s
    );
    assert_eq!(t.velocity_source, VelocitySource::ColumnRecentred);
    // The warm-up is one period of 0.1 Hz: longer than this file, so nothing is left.
    assert_eq!(t.warmup_samples(), 4);
}

#[test]
fn a_malformed_line_is_reported_with_its_file_and_line() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("10mm1Hz0A.txt.gz");
    gz(
        &path,
        "0.000 0.0 0.0 1.0\n0.001 0.1 100.0 2.0\n0.002 0.2 100.0\n0.003 0.3 100.0 3.0\n",
    );
    let err = data::load_utfsm_sinusoid(&path).expect_err("a three-column line must fail");
    match &err {
        IdentError::Malformed { file, line, .. } => {
            assert_eq!(file, &path);
            assert_eq!(*line, 3);
        }
        other => panic!("expected Malformed, got {other:?}"),
    }
    let text = err.to_string();
    assert!(text.contains("10mm1Hz0A.txt.gz:3:"), "{text}");

    let bad_number = dir.path().join("2mm5Hz1A.txt.gz");
    gz(
        &bad_number,
        "0.000 0.0 0.0 1.0\n0.005 x 0.0 1.0\n0.010 0.0 0.0 1.0\n",
    );
    match data::load_utfsm_sinusoid(&bad_number).expect_err("a word must fail") {
        IdentError::Malformed { line, message, .. } => {
            assert_eq!(line, 2);
            assert!(message.contains("displacement"), "{message}");
        }
        other => panic!("expected Malformed, got {other:?}"),
    }
}

#[test]
fn a_cut_gzip_stream_is_reported_as_truncated() {
    let dir = tempfile::tempdir().expect("tempdir");
    let whole = dir.path().join("whole.txt.gz");
    let mut text = String::new();
    for k in 0..5000 {
        text.push_str(&format!(
            "{:.3} {:.4} {:.4} {:.4}\n",
            k as f64 * 1e-3,
            (k as f64).sin(),
            1.0,
            2.0
        ));
    }
    gz(&whole, &text);
    let bytes = std::fs::read(&whole).expect("read");
    let path = dir.path().join("5mm3Hz0x5A.txt.gz");
    std::fs::write(&path, &bytes[..bytes.len() / 2]).expect("write");
    match data::load_utfsm_sinusoid(&path).expect_err("a cut file must fail") {
        IdentError::Truncated { file, line, .. } => {
            assert_eq!(file, path);
            assert!(line < 5000, "line {line}");
        }
        other => panic!("expected Truncated, got {other:?}"),
    }
}

#[test]
fn arts_csv_is_converted_and_checked_against_the_index_length() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir
        .path()
        .join("dataset-3__0.5Hz30lbtension1amplitude.csv.gz");
    gz(
        &path,
        "t_s,disp_in,friction_force_kip,vel_in_per_s,act_force1_lb,act_force2_lb\n\
         0.000000,0.000000,0.00000,0.00000,1.0,2.0\n\
         0.000977,1.000000,1.00000,2.00000,1.0,2.0\n\
         0.001953,2.000000,2.00000,2.00000,1.0,2.0\n",
    );
    let t = data::load_arts_csv(&path, Some(3)).expect("load");
    assert_eq!(t.family, Family::Fd);
    assert!((t.displacement_m[1] - M_PER_IN).abs() < 1e-15);
    assert!((t.force_n[1] - N_PER_KIP).abs() < 1e-9);
    assert!((t.force_n[1] - 4448.2216152605).abs() < 1e-6);
    assert!((t.velocity_m_s[1] - 2.0 * M_PER_IN).abs() < 1e-15);
    assert_eq!(t.velocity_source, VelocitySource::Column);
    assert!((t.tension_n().expect("tension") - 30.0 * N_PER_LBF).abs() < 1e-9);

    match data::load_arts_csv(&path, Some(4)).expect_err("one row short of the index") {
        IdentError::Truncated { message, .. } => assert!(message.contains("4"), "{message}"),
        other => panic!("expected Truncated, got {other:?}"),
    }
    let bad_header = dir
        .path()
        .join("dataset-3__1Hz30lbtension1amplitude.csv.gz");
    gz(
        &bad_header,
        "t_s,disp_mm,friction_force_kip,vel_in_per_s,act_force1_lb,act_force2_lb\n0,0,0,0,0,0\n",
    );
    match data::load_arts_csv(&bad_header, None).expect_err("a wrong unit in the header") {
        IdentError::Malformed { line, .. } => assert_eq!(line, 1),
        other => panic!("expected Malformed, got {other:?}"),
    }
}

/// A little-endian MAT-file with one double matrix, optionally inside a compressed element.
fn mat_file(rows: u32, cols: u32, values: &[f64], compressed: bool) -> Vec<u8> {
    let mut body = Vec::new();
    let tag = |b: &mut Vec<u8>, kind: u32, n: u32| {
        b.extend_from_slice(&kind.to_le_bytes());
        b.extend_from_slice(&n.to_le_bytes());
    };
    tag(&mut body, 6, 8);
    body.extend_from_slice(&6u32.to_le_bytes());
    body.extend_from_slice(&0u32.to_le_bytes());
    tag(&mut body, 5, 8);
    body.extend_from_slice(&rows.to_le_bytes());
    body.extend_from_slice(&cols.to_le_bytes());
    // The name in the small-element form.
    body.extend_from_slice(&((4u32 << 16) | 1).to_le_bytes());
    body.extend_from_slice(b"data");
    tag(&mut body, 9, (values.len() * 8) as u32);
    for v in values {
        body.extend_from_slice(&v.to_le_bytes());
    }
    let mut matrix = Vec::new();
    tag(&mut matrix, 14, body.len() as u32);
    matrix.extend_from_slice(&body);
    let mut out = vec![b' '; 128];
    let head = b"MATLAB 5.0 MAT-file, test";
    out[..head.len()].copy_from_slice(head);
    out[124] = 0;
    out[125] = 1;
    out[126] = b'I';
    out[127] = b'M';
    if compressed {
        let mut enc = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
        enc.write_all(&matrix).expect("zlib");
        let z = enc.finish().expect("zlib");
        tag(&mut out, 15, z.len() as u32);
        out.extend_from_slice(&z);
    } else {
        out.extend_from_slice(&matrix);
    }
    out
}

#[test]
fn the_mat_reader_reads_plain_and_compressed_matrices_and_rejects_a_cut_one() {
    let values: Vec<f64> = (0..12).map(f64::from).collect();
    for compressed in [false, true] {
        let bytes = mat_file(4, 3, &values, compressed);
        let m = dbw_ident::mat::read_double_matrix(&bytes, Path::new("x.mat")).expect("read");
        assert_eq!((m.rows, m.cols, m.name.as_str()), (4, 3, "data"));
        assert_eq!(m.column(1), &[4.0, 5.0, 6.0, 7.0]);
    }
    let bytes = mat_file(4, 3, &values, false);
    let cut = &bytes[..bytes.len() - 16];
    match dbw_ident::mat::read_double_matrix(cut, Path::new("cut.mat")).expect_err("cut") {
        IdentError::Binary { file, .. } => assert_eq!(file, PathBuf::from("cut.mat")),
        other => panic!("expected Binary, got {other:?}"),
    }
}

#[test]
fn the_published_mrd_data_load_with_their_documented_lengths_and_units() {
    let tests = data::load_mrd(&data_root()).expect("load the UTFSM data");
    let sines: Vec<_> = tests
        .iter()
        .filter(|t| t.dataset == "utfsm-sinusoidal")
        .collect();
    assert_eq!(sines.len(), 30);
    let one = sines
        .iter()
        .find(|t| t.name == "10mm1Hz0A")
        .expect("10mm1Hz0A");
    assert_eq!(one.len(), 11654, "rows of 10mm1Hz0A.txt.gz");
    assert!((one.time_s[1] - one.time_s[0] - 1e-3).abs() < 1e-12);
    for t in &sines {
        let Excitation::Sinusoid { amplitude_m, .. } = t.excitation else {
            panic!("{} is not a sinusoid", t.name);
        };
        let peak = t.displacement_m.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        // Smoothing blunts the peaks a little; a unit slip would be a factor of 1000.
        assert!(
            peak > 0.75 * amplitude_m && peak < 1.1 * amplitude_m,
            "{}: peak {peak} m for {amplitude_m} m",
            t.name
        );
        let dt = t.time_s[1] - t.time_s[0];
        assert!(
            (dt - 1e-3).abs() < 1e-9 || (dt - 5e-3).abs() < 1e-9,
            "{}: dt {dt}",
            t.name
        );
    }
    let f1 = sines
        .iter()
        .find(|t| t.name == "25mm0x5Hz1A")
        .expect("25mm0x5Hz1A");
    let fmax = f1.force_n.iter().fold(0.0f64, |a, f| a.max(f.abs()));
    assert!(fmax > 1000.0 && fmax < 2000.0, "1 A peak force {fmax} N");
    let eq: Vec<_> = tests
        .iter()
        .filter(|t| t.dataset == "utfsm-earthquake")
        .collect();
    assert_eq!(eq.len(), 5);
    assert!(eq.iter().all(|t| t.len() == 64648));
    assert_eq!(eq[4].drive, Drive::CurrentA(1.0));
    let raw = tests
        .iter()
        .find(|t| t.dataset == "utfsm-raw")
        .expect("raw file");
    assert!(!raw.usable(), "the raw file's current is not documented");
    assert_eq!(raw.len(), 7420);
}

#[test]
fn the_published_fd_data_load_with_the_index_lengths_and_their_tensions() {
    let root = data_root().join("arts-friction-damper");
    let index = data::load_arts_index(&root.join("index.csv")).expect("index");
    let tests = data::load_fd(&data_root()).expect("load the ARTS data");
    assert_eq!(tests.len(), index.len());
    for (name, rows) in &index {
        let t = tests.iter().find(|t| &t.name == name).expect("listed file");
        assert_eq!(t.len(), *rows, "{name}");
    }
    let quake = tests
        .iter()
        .find(|t| t.name == "dataset-2__KocaeliDBE")
        .expect("Kocaeli");
    assert_eq!(quake.excitation, Excitation::Record);
    assert!((quake.tension_n().expect("tension") / N_PER_LBF - 36.0).abs() < 1e-9);
    for t in tests.iter().filter(|t| t.dataset == "arts-4") {
        assert_eq!(
            t.velocity_source,
            VelocitySource::FromDisplacement,
            "{}",
            t.name
        );
        assert!(!t.usable());
        // The derived velocity reaches the stroke's π in/s at 1 in, 0.5 Hz, unlike the column.
        let vmax = t.velocity_m_s.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        assert!(
            vmax > 2.0 * M_PER_IN && vmax < 6.0 * M_PER_IN,
            "{}: {vmax}",
            t.name
        );
    }
    let sine = tests
        .iter()
        .find(|t| t.name == "dataset-3__1Hz30lbtension1amplitude")
        .expect("1 Hz 1 in");
    let xmax = sine
        .displacement_m
        .iter()
        .fold(0.0f64, |a, x| a.max(x.abs()));
    assert!((xmax / M_PER_IN - 1.0).abs() < 0.05, "{xmax} m");
}

#[test]
fn the_centred_moving_average_keeps_a_ramp_and_scales_a_sine_by_its_gain() {
    // A ramp is its own centred average, also where the window shrinks at the ends.
    let ramp: Vec<f64> = (0..50).map(|k| 0.3 * k as f64 - 2.0).collect();
    let smoothed = data::centred_moving_average(&ramp, 7);
    for (k, (a, b)) in ramp.iter().zip(&smoothed).enumerate() {
        assert!((a - b).abs() < 1e-12, "sample {k}: {a} vs {b}");
    }
    // A sampled sine: away from the ends, the average is the sine scaled by
    // sin(π f n dt) / (n sin(π f dt)) and shifted by half a sample for an even window.
    let (f, dt) = (1.3, 1e-3);
    let sine: Vec<f64> = (0..3000)
        .map(|k| (2.0 * std::f64::consts::PI * f * k as f64 * dt).sin())
        .collect();
    for n in [1usize, 25, 76] {
        let gain = data::moving_average_gain(f, dt, n);
        let shift = if n % 2 == 0 { 0.5 * dt } else { 0.0 };
        let smoothed = data::centred_moving_average(&sine, n);
        for (k, got) in smoothed.iter().enumerate().take(sine.len() - n).skip(n) {
            let expected = gain * (2.0 * std::f64::consts::PI * f * (k as f64 * dt + shift)).sin();
            assert!(
                (got - expected).abs() < 1e-9,
                "n {n}, sample {k}: {got} vs {expected}"
            );
        }
    }
    assert_eq!(data::smoothing_window(1.0, 1e-3), 100);
    assert_eq!(data::smoothing_window(0.1, 5e-3), 200);
    assert_eq!(data::smoothing_window(5.0, 1e-3), 20);
}
