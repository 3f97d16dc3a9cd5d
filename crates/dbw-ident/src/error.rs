//! What can go wrong while loading data, selecting tests, fitting and writing.

use std::path::PathBuf;

/// An identification error. Data errors name the file and, where there is one, the line.
#[derive(Debug, thiserror::Error)]
pub enum IdentError {
    /// A file or directory could not be read.
    #[error("{file}: cannot read: {source}")]
    Io {
        /// The file.
        file: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A line that does not hold what the format documents.
    #[error("{file}:{line}: {message}")]
    Malformed {
        /// The file.
        file: PathBuf,
        /// The 1-based line number in the decompressed text.
        line: usize,
        /// What is wrong with it.
        message: String,
    },
    /// The file ends early: a cut gzip stream, or fewer rows than the index lists.
    #[error("{file}:{line}: truncated: {message}")]
    Truncated {
        /// The file.
        file: PathBuf,
        /// The last line that could be read (1-based; 0 if none).
        line: usize,
        /// What was expected.
        message: String,
    },
    /// A table without a column the format requires (the generic bench format's header).
    #[error(
        "{file}:{line}: no {what} column: expected one of {}; found {}",
        .expected.join(", "),
        if .found.is_empty() { "no column".to_string() } else { .found.join(", ") }
    )]
    MissingColumn {
        /// The file.
        file: PathBuf,
        /// The 1-based line of the header row.
        line: usize,
        /// Which quantity is missing (`displacement`, `force`, `drive (coil current)`, ...).
        what: String,
        /// The column names (or other sources) that would have supplied it.
        expected: Vec<String>,
        /// The column names the header holds.
        found: Vec<String>,
    },
    /// A data set's description (the generic format's `tests.yaml`) that does not parse,
    /// holds an unknown key, or states facts that contradict each other or the data.
    #[error("{file}: {message}")]
    BadDescription {
        /// The description file.
        file: PathBuf,
        /// What is wrong, naming the test and key at fault.
        message: String,
    },
    /// An output directory that already holds files: a conversion never mixes its files
    /// with others or overwrites them.
    #[error("{dir}: refusing to write into a directory that is not empty")]
    OutputNotEmpty {
        /// The directory.
        dir: PathBuf,
    },
    /// A binary file (the MATLAB record) whose structure is not the documented one.
    #[error("{file}: byte {offset}: {message}")]
    Binary {
        /// The file.
        file: PathBuf,
        /// Byte offset of the element at fault (in the decompressed stream).
        offset: usize,
        /// What is wrong.
        message: String,
    },
    /// A test name that does not encode what its data set's naming promises.
    #[error("{file}: cannot read the test conditions from the name `{name}`: {message}")]
    BadName {
        /// The file.
        file: PathBuf,
        /// The name.
        name: String,
        /// What is missing.
        message: String,
    },
    /// A selection rule that does not parse.
    #[error("rule `{rule}`: {message}")]
    BadRule {
        /// The rule as given.
        rule: String,
        /// What is wrong.
        message: String,
    },
    /// A split that puts a test in both the training and the validation set, or leaves a
    /// side empty.
    #[error("split `{rule}`: {message}")]
    BadSplit {
        /// The rule.
        rule: String,
        /// What is wrong.
        message: String,
    },
    /// The fit could not proceed (no usable samples, singular normal equations, ...).
    #[error("fit: {0}")]
    Fit(String),
    /// The parameter file written does not load back as the damper node's parameters.
    #[error("parameter file {file}: {message}")]
    ParamFile {
        /// The file.
        file: PathBuf,
        /// The loader's message.
        message: String,
    },
    /// A plot could not be drawn.
    #[error("plot {file}: {message}")]
    Plot {
        /// The file.
        file: PathBuf,
        /// The backend's message.
        message: String,
    },
}

/// The crate's result type.
pub type Result<T> = std::result::Result<T, IdentError>;
