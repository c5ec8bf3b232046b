//! One module per subcommand.

pub mod args;
pub mod bench;
pub mod convert;
pub mod info;
pub mod merge;
pub mod render;
pub mod stats;

/// An error a subcommand stops on (per-file errors are printed as they come instead).
pub type CmdError = Box<dyn std::error::Error + Send + Sync>;
