pub mod bench;
pub mod env;
pub mod features;
pub mod partition;
pub mod pretrain;
pub mod render;
pub mod run;
pub mod train;
