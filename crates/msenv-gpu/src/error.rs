//! msenv-gpu's errors, typed (habit 7 of the style guide): what the caller
//! can act on — no adapter, a limit, a missing capability — apart from
//! failures of the device itself.

/// Every GPU error says what failed and, for limits, by how much.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// wgpu found no adapter.
    #[error("no GPU adapter: {0}")]
    NoAdapter(String),
    /// The adapter would not open a device.
    #[error("cannot open the GPU device: {0}")]
    Device(String),
    /// The job needs more than a device limit allows.
    #[error("device limit {what} is {have}, this job needs {want}")]
    Limit { what: &'static str, have: u64, want: u64 },
    /// A GPU buffer this job needs is larger than the device allows.
    #[error("{what} needs a {need_mib:.0} MiB GPU buffer; this device allows {limit_mib:.0} MiB")]
    Buffer { what: String, need_mib: f64, limit_mib: f64 },
    /// The device lacks a capability this job needs (seamless cube maps,
    /// compute shaders); the message says which.
    #[error("{0}")]
    Unsupported(String),
    /// Waiting for the queue failed (a lost device, say).
    #[error("GPU wait failed: {0}")]
    Wait(String),
    /// Mapping a buffer for reading failed.
    #[error("{0}")]
    Readback(String),
    /// The device was lost, or reported an error outside any error scope
    /// (`Gpu::check`): nothing it computed since can be trusted.
    #[error("GPU: {0}")]
    Lost(String),
}
