//! A bad learner setting is refused before any work, as a typed error naming the key and value.

use gsl_rl::dapg::DapgConfig;
use gsl_rl::{Error, Ppo, PpoConfig};

#[test]
fn the_defaults_are_valid() {
    PpoConfig::default().validate().unwrap();
    DapgConfig::default().validate().unwrap();
}

#[test]
fn each_out_of_range_key_is_named_with_its_value() {
    let cases: Vec<(PpoConfig, &str, &str)> = vec![
        (PpoConfig { num_envs: 0, ..PpoConfig::default() }, "num_envs", "0"),
        (PpoConfig { gamma: 1.5, ..PpoConfig::default() }, "gamma", "1.5"),
        (PpoConfig { gae_lambda: -0.1, ..PpoConfig::default() }, "gae_lambda", "-0.1"),
        (PpoConfig { learning_rate: f32::NAN, ..PpoConfig::default() }, "learning_rate", "NaN"),
        (PpoConfig { target_kl: Some(0.0), ..PpoConfig::default() }, "target_kl", "0"),
        (PpoConfig { hidden: vec![], ..PpoConfig::default() }, "hidden", "[]"),
        (PpoConfig { hidden: vec![16_000, 16_000], ..PpoConfig::default() }, "hidden", "[16000, 16000]"),
        (PpoConfig { minibatch_size: 10_000, ..PpoConfig::default() }, "minibatch_size", "10000"),
    ];
    for (cfg, key, value) in cases {
        let err = cfg.validate().unwrap_err();
        let Error::Config { key: got_key, value: got_value, .. } = &err else {
            panic!("not a config error: {err}")
        };
        assert_eq!((*got_key, got_value.as_str()), (key, value), "{err}");
        assert!(err.to_string().starts_with(&format!("{key} = {value} ")), "{err}");
    }
    let bad = DapgConfig { lambda1: 2.0, ..DapgConfig::default() };
    assert!(matches!(bad.validate(), Err(Error::Config { key: "lambda1", .. })));
}

#[test]
fn ppo_new_refuses_a_bad_config() {
    let cfg = PpoConfig { epochs: 0, ..PpoConfig::default() };
    match Ppo::new(cfg, 3, 1, 1.0, 0) {
        Err(Error::PpoConfig(e)) if matches!(*e, Error::Config { key: "epochs", .. }) => {}
        Err(other) => panic!("wrong error: {other}"),
        Ok(_) => panic!("a config with epochs = 0 was accepted"),
    }
}
