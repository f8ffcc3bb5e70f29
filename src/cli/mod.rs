//! One module per subcommand.

pub mod calib;
pub mod export_scene;
