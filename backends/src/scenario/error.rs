//! What can be wrong with a scenario's content, typed: the field's dotted
//! path, and its value and allowed range, or what is missing or malformed.

use crate::BackendError;

/// One thing wrong with one field of a scenario. `field` is the dotted path
/// a user would edit (`muscles.A.x0`, `model.mass[1]`, `conditions.aA.aB`).
/// [`BackendError::Scenario`] pairs it with the file it is in.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FieldError {
    /// `field` holds `value`, outside `allowed`.
    #[error("{field} = {value} is out of range: must be {allowed}")]
    OutOfRange {
        /// Dotted path of the field.
        field: String,
        /// The value found, as written in the message (`0.5`, `3.141593 rad`).
        value: String,
        /// The allowed range, in words.
        allowed: String,
    },
    /// `field` is required here and absent.
    #[error("{field} is missing: {needed}")]
    Missing {
        /// Dotted path of the field.
        field: String,
        /// What it must hold, or when it is needed.
        needed: String,
    },
    /// A per-joint `field` has `found` values for a limb of `joints`.
    #[error(
        "{field} has {found} values; the limb has {joints} joints (give one value for all, or {joints})"
    )]
    Length {
        /// Dotted path of the field.
        field: String,
        /// How many values the file gives.
        found: usize,
        /// How many joints the limb has.
        joints: usize,
    },
    /// `field` has the wrong type or form, names something unknown,
    /// or does not go with another field.
    #[error("{field}: {message}")]
    Invalid {
        /// Dotted path of the field (a table, `muscles`, when it is a
        /// combination of its fields).
        field: String,
        /// What is wrong.
        message: String,
    },
    /// The text is not TOML, or not of the scenario's shape (an unknown
    /// key, a missing table), as the TOML reader says it, under the dotted
    /// key where it is known.
    #[error("{}{message}", key.as_ref().map(|k| format!("{k}: ")).unwrap_or_default())]
    Syntax {
        /// The dotted key on the offending line, when one can be found.
        key: Option<String>,
        /// The reader's message.
        message: String,
    },
}

impl FieldError {
    /// `field` holds `value`, outside `allowed`.
    pub(crate) fn out_of_range(
        field: impl Into<String>,
        value: impl std::fmt::Display,
        allowed: impl Into<String>,
    ) -> Self {
        Self::OutOfRange {
            field: field.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }

    /// `field` is required and absent.
    pub(crate) fn missing(field: impl Into<String>, needed: impl Into<String>) -> Self {
        Self::Missing {
            field: field.into(),
            needed: needed.into(),
        }
    }

    /// `field` is malformed.
    pub(crate) fn invalid(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self::Invalid {
            field: field.into(),
            message: message.into(),
        }
    }

    /// A setup error of another part (the solver settings, a schedule)
    /// reported under the scenario table `table` it came from: a parameter
    /// out of range keeps its value and range, under `table.field`.
    pub(crate) fn within(table: &str, error: BackendError) -> Self {
        match error {
            BackendError::InvalidParameter {
                field,
                value,
                allowed,
            } => Self::out_of_range(format!("{table}.{field}"), value, allowed),
            other => Self::invalid(table, other.to_string()),
        }
    }

    /// The dotted path of the field, where there is one.
    pub fn field(&self) -> Option<&str> {
        match self {
            Self::OutOfRange { field, .. }
            | Self::Missing { field, .. }
            | Self::Length { field, .. }
            | Self::Invalid { field, .. } => Some(field),
            Self::Syntax { key, .. } => key.as_deref(),
        }
    }
}

/// A scenario builder's result.
pub(super) type Built<T> = Result<T, FieldError>;

/// Why a scenario file could not be read as text.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FileError {
    /// No file at the path, and no built-in scenario of that name.
    #[error("no such file, and no built-in scenario of that name (built-in: {builtin})")]
    NotFound {
        /// The built-in names, comma-separated.
        builtin: String,
    },
    /// The file system refused (permissions, a vanished file).
    #[error("cannot read the file: {0}")]
    Unreadable(String),
    /// A directory, FIFO or device: reading it could block or never end.
    #[error("not a regular file")]
    NotRegular,
    /// Larger than [`MAX_FILE_BYTES`](super::MAX_FILE_BYTES).
    #[error("{bytes} bytes: a scenario file may have at most {limit}")]
    TooLarge {
        /// The file's size.
        bytes: u64,
        /// The limit.
        limit: u64,
    },
    /// Not UTF-8 text.
    #[error("the file is not UTF-8 text (invalid byte at offset {offset})")]
    NotUtf8 {
        /// Where the first invalid byte is.
        offset: usize,
    },
}
