//! Reading one frame of a simulation cache into a volume, and telling a Mantaflow cache:
//! the `vdb-frame` crate, which the C ABI's optional `.vdb` support shares.

pub use vdb_frame::*;
