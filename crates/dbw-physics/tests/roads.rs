//! The road generators against the paper's r.m.s. and their theoretical spectra.
//!
//! The spectral check is made in one-third-octave bands over 0.5-30 Hz: the band that
//! matters for the car (the body mode near 1.15 Hz and the wheel-hop mode near 14.6 Hz,
//! with margins), at both of the paper's speeds. Welch's estimate is averaged over each
//! band and compared with the band mean of the theoretical density.

mod common;

use common::scenario;
use dbw_physics::params::Iso8608Class;
use dbw_physics::params::RoadParams;
use dbw_physics::road::{
    RoadGenerator, iso8608_equivalent_psd, iso8608_psd, road_a_design_variance, road_a_psd,
    road_b_psd, speed_m_s,
};
use dbw_physics::spectral::welch;

fn profile(road: &RoadParams, h: f64, seconds: f64) -> Vec<f64> {
    let mut g = RoadGenerator::new(road, h);
    let n = (seconds / h).round() as usize;
    (0..n).map(|_| g.next_sample().z0_m).collect()
}

fn road(profile: &str, speed_kmh: f64, seed: u64) -> RoadParams {
    let mut r = scenario(&[], 1.0).road;
    r.profile = dbw_physics::params::RoadKind::parse(profile).expect("a road name");
    r.speed_kmh = speed_kmh;
    r.seed = seed;
    r
}

fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
}

/// Band means of the estimate and of the theory in one-third-octave bands over [lo, hi].
fn band_ratios(
    signal: &[f64],
    h: f64,
    segment: usize,
    theory: impl Fn(f64) -> f64,
    lo: f64,
    hi: f64,
) -> Vec<(f64, f64)> {
    let psd = welch(signal, 1.0 / h, segment);
    let mut out = Vec::new();
    let mut centre = lo;
    while centre <= hi * 1.0001 {
        let (a, b) = (
            centre * 2f64.powf(-1.0 / 6.0),
            centre * 2f64.powf(1.0 / 6.0),
        );
        let (mut est, mut th, mut n) = (0.0, 0.0, 0);
        for (f, d) in psd.frequency_hz.iter().zip(&psd.density) {
            if *f >= a && *f < b {
                est += d;
                th += theory(*f);
                n += 1;
            }
        }
        assert!(n >= 2, "band at {centre} Hz holds {n} Welch bins");
        out.push((centre, est / th));
        centre *= 2f64.powf(1.0 / 3.0);
    }
    out
}

#[test]
fn road_a_band_reaches_the_papers_rms() {
    let r = road("A", 50.0, 1);
    let design = road_a_design_variance(&r.road_a).sqrt();
    assert!(
        (design / 0.012 - 1.0).abs() < 0.05,
        "design r.m.s. {design} m"
    );
}

#[test]
fn road_rms_is_the_papers_0_012_m_over_a_long_profile() {
    // Road A's r.m.s. is dominated by wavelengths of hundreds of metres: 2 hours at
    // 50 km/h cover 100 km. Road B's correlation length is 1/a = 4.5 m: 1 hour is plenty.
    let a = profile(&road("A", 50.0, 7), 0.05, 7200.0);
    let b = profile(&road("B", 50.0, 7), 0.001, 3600.0);
    for (name, x) in [("A", &a), ("B", &b)] {
        let r = rms(x);
        println!("road {name}: r.m.s. {r:.5} m");
        assert!((r / 0.012 - 1.0).abs() < 0.05, "road {name}: r.m.s. {r} m");
    }
}

#[test]
fn road_b_welch_psd_matches_eq_15_corrected() {
    for kmh in [50.0, 90.0] {
        let r = road("B", kmh, 3);
        let h = 0.001;
        let x = profile(&r, h, 3600.0);
        let v = speed_m_s(kmh);
        let bands = band_ratios(&x, h, 1 << 14, |f| road_b_psd(&r.road_b, v, f), 0.5, 30.0);
        let worst = bands
            .iter()
            .map(|(_, r)| (r - 1.0).abs())
            .fold(0.0, f64::max);
        println!("road B at {kmh} km/h: worst band |Welch/theory - 1| = {worst:.3}");
        for (f, ratio) in bands {
            assert!(
                (ratio - 1.0).abs() < 0.10,
                "road B at {kmh} km/h, band {f:.2} Hz: Welch / theory = {ratio:.3}"
            );
        }
    }
}

#[test]
fn road_a_welch_psd_matches_eq_13() {
    for kmh in [50.0, 90.0] {
        let r = road("A", kmh, 3);
        // 500 Hz sampling: above twice the highest harmonic (125 Hz at 90 km/h), so that
        // nothing aliases into the band.
        let h = 0.002;
        let x = profile(&r, h, 1200.0);
        let v = speed_m_s(kmh);
        let bands = band_ratios(&x, h, 1 << 13, |f| road_a_psd(&r.road_a, v, f), 0.5, 30.0);
        let worst = bands
            .iter()
            .map(|(_, r)| (r - 1.0).abs())
            .fold(0.0, f64::max);
        println!("road A at {kmh} km/h: worst band |Welch/theory - 1| = {worst:.3}; {bands:.3?}");
        for (f, ratio) in bands {
            assert!(
                (ratio - 1.0).abs() < 0.10,
                "road A at {kmh} km/h, band {f:.2} Hz: Welch / theory = {ratio:.3}"
            );
        }
    }
}

#[test]
fn iso8608_class_c_welch_psd_matches_the_standards_line() {
    for kmh in [50.0, 90.0] {
        let r = road("iso8608:C", kmh, 5);
        let h = 0.002;
        let x = profile(&r, h, 1200.0);
        let v = speed_m_s(kmh);
        let class = Iso8608Class::parse("C").expect("a class");
        // The profile is a sum of harmonics, one per grid cell of v·Δn in frequency, whose
        // jittered lines fall into a band in whole numbers: a band's estimate is its share
        // of lines, not an average that a longer record refines. From the band that holds
        // at least ten cells (a third-octave is 0.23 f wide) that count is within 10 %.
        let lowest = 10.0 * v * r.iso8608.wavenumber_step_cycles_per_m / 0.2316;
        let lo = 2f64.powf((3.0 * lowest.log2()).ceil() / 3.0);
        let bands = band_ratios(&x, h, 1 << 13, |f| iso8608_psd(class, v, f), lo, 30.0);
        for (f, ratio) in bands {
            assert!(
                (ratio - 1.0).abs() < 0.10,
                "ISO 8608 C at {kmh} km/h, band {f:.2} Hz: Welch / theory = {ratio:.3}"
            );
        }
    }
}

#[test]
fn iso8608_classes_have_the_standards_reference_psd_and_bounds() {
    // ISO 8608 Table: G_d(n0) geometric means 16, 64, 256, ... 262144 x 1e-6 m^3.
    let means: Vec<f64> = Iso8608Class::ALL
        .iter()
        .map(|c| c.reference_psd_m3() * 1e6)
        .collect();
    assert_eq!(
        means,
        [
            16.0, 64.0, 256.0, 1024.0, 4096.0, 16384.0, 65536.0, 262144.0
        ]
    );
    for c in Iso8608Class::ALL {
        // The class of its own mean, and of just inside either bound.
        let g = c.reference_psd_m3();
        assert_eq!(Iso8608Class::of_reference_psd(g), Some(c));
        assert_eq!(Iso8608Class::of_reference_psd(1.99 * g), Some(c));
        if c.letter() != 'A' {
            assert_eq!(Iso8608Class::of_reference_psd(0.51 * g), Some(c));
        }
    }
    assert_eq!(Iso8608Class::of_reference_psd(2.0 * 262144e-6), None);
    assert!(Iso8608Class::parse("i").is_none() && Iso8608Class::parse("CC").is_none());
}

#[test]
fn the_papers_roads_rank_as_iso8608_a_and_c() {
    // A spatial PSD is the temporal one at 1 m/s. Road A (n2 = 1.7 above the break) fits
    // the waviness-2 line at 2.7e-5 m^3, class A; road B at 2.1e-4 m^3, class C.
    let r = road("A", 50.0, 1);
    let a = iso8608_equivalent_psd(|n| road_a_psd(&r.road_a, 1.0, n));
    let b = iso8608_equivalent_psd(|n| road_b_psd(&r.road_b, 1.0, n));
    println!("ISO 8608 G_d(n0): road A {a:.3e} m^3, road B {b:.3e} m^3");
    assert_eq!(
        Iso8608Class::of_reference_psd(a).map(|c| c.letter()),
        Some('A')
    );
    assert_eq!(
        Iso8608Class::of_reference_psd(b).map(|c| c.letter()),
        Some('C')
    );
    // And a class's own line comes back as itself.
    let c = Iso8608Class::parse("E").expect("a class");
    let e = iso8608_equivalent_psd(|n| iso8608_psd(c, 1.0, n));
    assert!((e / c.reference_psd_m3() - 1.0).abs() < 1e-9);
}

#[test]
fn a_seed_gives_the_same_profile_and_another_seed_another() {
    for name in ["A", "B"] {
        let one = profile(&road(name, 50.0, 42), 0.001, 5.0);
        let again = profile(&road(name, 50.0, 42), 0.001, 5.0);
        let other = profile(&road(name, 50.0, 43), 0.001, 5.0);
        assert_eq!(one, again, "road {name}: same seed, different profile");
        assert_ne!(one, other, "road {name}: different seeds, same profile");
    }
}

#[test]
fn road_a_is_the_same_spatial_profile_at_every_speed() {
    // The harmonic amplitudes and wavenumbers do not depend on v: z0 at distance d is the
    // same at 50 and at 90 km/h.
    let slow = road("A", 50.0, 5);
    let fast = road("A", 90.0, 5);
    let (hs, hf) = (0.0018, 0.001);
    let a = profile(&slow, hs, 3.6);
    let b = profile(&fast, hf, 2.0);
    // d = v t: 50/3.6 * 0.0018 k = 90/3.6 * 0.001 k.
    for k in (0..a.len().min(b.len())).step_by(97) {
        assert!(
            (a[k] - b[k]).abs() < 1e-12,
            "sample {k}: {} vs {}",
            a[k],
            b[k]
        );
    }
}
