//! The library's errors: a bad argument (the caller's to fix, named), an
//! input file (from msenv-io, naming the file), or the GPU.

/// Every error says what is wrong and, for files, which file.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// An option or argument out of range; the message names it.
    #[error("{0}")]
    Invalid(String),
    /// Reading or writing a file.
    #[error(transparent)]
    Io(#[from] msenv_io::error::Error),
    /// The GPU device or a GPU pass.
    #[error(transparent)]
    Gpu(#[from] msenv_gpu::GpuError),
}

pub type Result<T> = std::result::Result<T, Error>;

/// `Err(Error::Invalid(..))` with a formatted message.
macro_rules! invalid {
    ($($t:tt)*) => { return Err($crate::error::Error::Invalid(format!($($t)*))) };
}
pub(crate) use invalid;
