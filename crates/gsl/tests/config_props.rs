//! Random configs never panic: every key of the real config, set to random values of every
//! TOML type (NaN, infinities, huge and negative numbers, strings, arrays), is either accepted
//! or refused with an error; an accepted one passes its own checks again after a round trip.

use gsl::pipeline::config::{Preset, RunConfig};
use proptest::prelude::*;

/// (section, key) of every leaf of the default config.
fn keys() -> Vec<(String, String)> {
    let table = toml::Table::try_from(RunConfig::preset(Preset::Quick)).unwrap();
    let mut out = Vec::new();
    for (section, v) in &table {
        match v {
            toml::Value::Table(t) => {
                for (k, v) in t {
                    match v {
                        toml::Value::Table(inner) => {
                            out.extend(inner.keys().map(|ik| (format!("{section}.{k}"), ik.clone())))
                        }
                        _ => out.push((section.clone(), k.clone())),
                    }
                }
            }
            _ => out.push((String::new(), section.clone())),
        }
    }
    out
}

fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<i64>().prop_map(|v| v.to_string()),
        (-3i64..5000).prop_map(|v| v.to_string()),
        any::<f64>().prop_map(|v| if v.is_finite() { format!("{v:e}") } else { "nan".into() }),
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("-0.0".to_string()),
        any::<bool>().prop_map(|v| v.to_string()),
        "[a-z_\\-]{0,12}".prop_map(|s| format!("{s:?}")),
        prop::collection::vec(-5i64..100_000, 0..4).prop_map(|v| format!("{v:?}")),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn random_configs_are_accepted_or_refused_never_a_panic(
        picks in prop::collection::vec((any::<prop::sample::Index>(), value()), 1..5)
    ) {
        let keys = keys();
        let mut text = String::new();
        for (i, v) in &picks {
            let (section, key) = &keys[i.index(keys.len())];
            if section.is_empty() {
                text.push_str(&format!("{key} = {v}\n"));
            } else {
                text.push_str(&format!("[{section}]\n{key} = {v}\n"));
            }
        }
        if let Ok(cfg) = RunConfig::parse_over(RunConfig::preset(Preset::Quick), &text) {
            // What is accepted stays valid through the file it is saved as.
            let again = RunConfig::parse_saved(&cfg.to_toml());
            prop_assert!(again.is_ok(), "{text}\n{:?}", again.err());
        }
    }
}
