//! One module per subcommand, and [`objective`], the flags `train` and `experiment` share.

pub mod calib;
pub mod eval;
pub mod experiment;
pub mod export_scene;
pub mod generate;
pub mod inspect;
pub mod objective;
pub mod predict;
pub mod train;
