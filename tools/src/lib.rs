//! The `plume` library behind the command: wires `vdb-sys` to `volume-core` (reading
//! simulation caches into volumes) for the CLI, and later the C ABI.

pub mod deep_image;
pub mod depth_pass;
pub mod frame;
pub mod image;
pub mod inputs;
pub mod interrupt;
pub mod memory;
pub mod merge;
pub mod overrides;
pub mod progress;
pub mod quick_look;
pub mod rendered;
pub mod resume;
pub mod shot;
