//! One module per subcommand.

pub mod calib;
