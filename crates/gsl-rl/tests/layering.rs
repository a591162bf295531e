//! The learner knows environments only through `gsl-env-api` (`cargo tree -p gsl-rl -e normal`
//! shows no `gsl-env`); the faucet suite is a dev-dependency for the tests.

#[test]
fn gsl_rl_depends_on_the_env_interface_not_on_an_environment() {
    let manifest = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/Cargo.toml")).unwrap();
    let deps: Vec<&str> = manifest
        .split("\n[")
        .filter(|section| section.starts_with("dependencies]"))
        .flat_map(|section| section.lines().skip(1))
        .filter_map(|l| l.split(['.', ' ', '=']).next())
        .filter(|name| !name.is_empty())
        .collect();
    assert!(deps.contains(&"gsl-env-api"), "{deps:?}");
    assert!(!deps.contains(&"gsl-env"), "gsl-rl must not depend on gsl-env: {deps:?}");
}
