pub mod bench;
pub mod env;
pub mod partition;
pub mod train;
