pub mod bench;
pub mod env;
pub mod partition;
