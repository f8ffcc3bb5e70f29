//! svdist's on-disk format: WoodScape-compatible surround-view datasets with exact ground truth.
//!
//! - [`generate`]: plan, render and write a dataset (`svdist generate`), deterministic,
//!   resumable and shardable.
//! - [`validate`]: check one (`svdist inspect`); [`preview`]: a contact sheet of one frame.
//! - [`reader`]: read svdist's layout and the real WoodScape release into samples.
//! - [`config`], [`plan`], [`layout`], [`manifest`], [`splits`], [`codec`]: the pieces.
//!
//! Nothing here knows about training frameworks.

pub mod annotations;
pub mod codec;
pub mod config;
pub mod error;
pub mod expected;
pub mod flow;
pub mod fs;
#[cfg(feature = "render")]
pub mod generate;
pub mod json;
pub mod layout;
pub mod manifest;
#[cfg(feature = "render")]
pub mod online;
pub mod plan;
pub mod preview;
pub mod reader;
#[cfg(feature = "render")]
pub mod render;
pub mod resize;
pub mod source;
pub mod splits;
pub mod validate;

pub use config::{GenerateConfig, Overrides, Preset};
pub use error::{DatasetError, Result};
#[cfg(feature = "render")]
pub use generate::{GenerateOptions, GenerateReport, Shard, generate};
pub use layout::{FileKind, Layout, image_name};
pub use manifest::Manifest;
pub use plan::Plan;
pub use reader::{Dataset, DatasetKind, Entry, Filter, LoadOptions, Sample};
pub use source::{DiskSource, SampleSource, batch_indices};
pub use splits::Split;
pub use validate::{Report, Summary, validate};
