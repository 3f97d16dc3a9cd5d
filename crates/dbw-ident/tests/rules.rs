//! The held-out protocols on the published data: no test is ever on both sides, the sides
//! hold what the protocols say, unusable tests are never selected, and an overlapping or
//! empty split is refused.

use dbw_ident::IdentError;
use dbw_ident::data::{Family, N_PER_LBF, Test, load_family};
use dbw_ident::rules::{self, Filter};

fn tests(family: Family) -> Vec<Test> {
    load_family(family, &dbw_ident::default_data_dir()).expect("the published data load")
}

#[test]
fn no_preset_puts_a_test_in_both_training_and_validation() {
    for family in [Family::Mrd, Family::Fd] {
        let all = tests(family);
        let presets = rules::presets(family);
        assert!(!presets.is_empty());
        for p in presets {
            let s = rules::split(&all, family, Some(p.name), None, &|t: &Test| t.usable())
                .unwrap_or_else(|e| panic!("preset {}: {e}", p.name));
            assert!(!s.train.is_empty() && !s.validate.is_empty(), "{}", p.name);
            for i in &s.train {
                assert!(
                    !s.validate.contains(i),
                    "{}: {} on both sides",
                    p.name,
                    all[*i].name
                );
            }
            for i in s.train.iter().chain(&s.validate) {
                assert!(
                    all[*i].usable(),
                    "{}: selected unusable {}",
                    p.name,
                    all[*i].name
                );
                assert_eq!(all[*i].family, family);
            }
        }
    }
}

#[test]
fn the_default_rules_select_what_the_protocols_say() {
    let mrd = tests(Family::Mrd);
    let s = rules::split(&mrd, Family::Mrd, None, None, &|t: &Test| t.usable()).expect("split");
    assert_eq!(s.label, "current");
    assert_eq!((s.train.len(), s.validate.len()), (18, 12));
    for &i in &s.train {
        let c = mrd[i].current_a().expect("current");
        assert!([0.0, 0.5, 1.0].contains(&c), "{}", mrd[i].name);
    }
    for &i in &s.validate {
        let c = mrd[i].current_a().expect("current");
        assert!([0.25, 0.75].contains(&c), "{}", mrd[i].name);
    }
    let s = rules::split(&mrd, Family::Mrd, Some("stroke"), None, &|t: &Test| {
        t.usable()
    })
    .expect("stroke");
    assert_eq!((s.train.len(), s.validate.len()), (15, 15));
    assert!(s.validate.iter().all(|&i| mrd[i].name.starts_with("25mm")));
    assert!(s.train.iter().all(|&i| !mrd[i].name.starts_with("25mm")));

    let fd = tests(Family::Fd);
    let s = rules::split(&fd, Family::Fd, None, None, &|t: &Test| t.usable()).expect("fd");
    assert_eq!(s.label, "frequency");
    let names =
        |idx: &[usize]| -> Vec<String> { idx.iter().map(|&i| fd[i].name.clone()).collect() };
    assert_eq!(s.train.len(), 6, "{:?}", names(&s.train));
    assert!(s.train.iter().all(|&i| {
        (fd[i].tension_n().expect("tension") / N_PER_LBF - 30.0).abs() < 1e-9
            && (fd[i].name.contains("__0.5Hz") || fd[i].name.contains("__1Hz"))
    }));
    let v = names(&s.validate);
    assert_eq!(v.len(), 5, "{v:?}");
    assert!(v.iter().any(|n| n == "dataset-2__KocaeliDBE"), "{v:?}");
}

#[test]
fn an_overlapping_or_empty_split_is_refused() {
    let mrd = tests(Family::Mrd);
    let err = rules::split(
        &mrd,
        Family::Mrd,
        Some("kind=sine"),
        Some("current_a=0.25"),
        &|t: &Test| t.usable(),
    )
    .expect_err("0.25 A tests are on both sides");
    match err {
        IdentError::BadSplit { message, .. } => {
            assert!(message.contains("both"), "{message}");
            assert!(message.contains("0x25A"), "{message}");
        }
        other => panic!("expected BadSplit, got {other:?}"),
    }
    let err = rules::split(&mrd, Family::Mrd, Some("current_a=3"), None, &|t: &Test| {
        t.usable()
    })
    .expect_err("no test at 3 A");
    assert!(matches!(err, IdentError::BadSplit { .. }), "{err:?}");
    // `rest` takes every usable test not in training, and never the raw file.
    let s = rules::split(
        &mrd,
        Family::Mrd,
        Some("kind=sine,amplitude_mm=2"),
        Some("rest"),
        &|t: &Test| t.usable(),
    )
    .expect("rest");
    assert_eq!(s.train.len(), 5);
    assert_eq!(
        s.validate.len(),
        25 + 5,
        "the other sinusoids and the earthquake columns"
    );
}

#[test]
fn filters_parse_and_reject_unknown_keys() {
    assert!(Filter::parse("kind=sine,current_a=0|0.5;kind=record").is_ok());
    assert!(matches!(
        Filter::parse("voltage=12"),
        Err(IdentError::BadRule { .. })
    ));
    assert!(matches!(
        Filter::parse("current_a=high"),
        Err(IdentError::BadRule { .. })
    ));
}
