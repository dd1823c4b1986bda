//! Batches of frames: which frames a manifest lists, which of them one
//! shard of a cluster job renders, and how much memory the process holds.
//!
//! The pipelined renderer itself lives in the command line (`vkshade
//! batch`); what is here has no threads or devices, so that the rules a
//! cluster relies on (every frame rendered by exactly one shard, frame
//! numbers that do not depend on the shard) can be tested on their own.

mod gbuffers;
mod in_flight;
mod manifest;
mod resident;
mod shard;

pub use gbuffers::GBufferCache;
pub use in_flight::InFlight;
pub use manifest::{FrameEntry, load_manifest};
pub use resident::{Resident, resident};
pub use shard::Shard;
