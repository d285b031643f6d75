//! The error every user input reports: a scenario, a setting, a file. It sits on the ground floor
//! (it imports nothing of the crate's but the file reader's error), so the settings description,
//! the plug-ins and the scenario that gathers them all report the same way.

use crate::input_file::InputFileError;

/// A problem with a scenario.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioError {
    /// The TOML did not parse or did not match the schema (the message carries line and column).
    #[error("{origin}: {message}")]
    Parse {
        /// File name or "scenario".
        origin: String,
        /// The parser's message.
        message: String,
    },
    /// A value out of its allowed range.
    #[error("{field} = {value}: {reason}")]
    Invalid {
        /// Dotted path of the field.
        field: String,
        /// The value given.
        value: String,
        /// What is allowed.
        reason: String,
    },
    /// A file could not be read.
    #[error("{path}: {message}")]
    Io {
        /// The path.
        path: String,
        /// What went wrong.
        message: String,
    },
}

impl From<InputFileError> for ScenarioError {
    fn from(e: InputFileError) -> Self {
        let message = e.to_string();
        let path = match e {
            InputFileError::Io { path, .. }
            | InputFileError::TooLarge { path, .. }
            | InputFileError::NotUtf8 { path, .. } => path,
        };
        let message = message
            .strip_prefix(&format!("{path}: "))
            .unwrap_or(&message)
            .to_string();
        ScenarioError::Io { path, message }
    }
}
