//! One module per subcommand.

pub mod calib;
pub mod export_scene;
pub mod generate;
pub mod inspect;
pub mod train;
