pub mod bench;
pub mod partition;
