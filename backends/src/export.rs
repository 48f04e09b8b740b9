//! The limb written out for the tools people already use: an engine that
//! builds the limb in another tool's terms declares the formats it writes
//! ([`Capabilities::exports`](crate::Capabilities::exports)) and writes
//! them from the code it builds the limb with ([`Backend::export`](crate::Backend::export)),
//! never a second writer (docs/backends.md, "Exporting the limb").

use crate::BackendError;

/// A file format the limb can be written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ExportFormat {
    /// OpenSim's model file (`.osim`): the limb with its muscles.
    Osim,
    /// MuJoCo's model file (MJCF, `.xml`).
    Mjcf,
    /// The Unified Robot Description Format (`.urdf`): the skeleton only
    /// (links, inertias, joints, limits; URDF has no muscles).
    Urdf,
}

impl ExportFormat {
    /// Every format, in the order `--format` lists them.
    pub const ALL: [ExportFormat; 3] = [ExportFormat::Osim, ExportFormat::Mjcf, ExportFormat::Urdf];

    /// The name `--format` takes.
    pub fn as_str(self) -> &'static str {
        match self {
            ExportFormat::Osim => "osim",
            ExportFormat::Mjcf => "mjcf",
            ExportFormat::Urdf => "urdf",
        }
    }

    /// The file name's usual ending.
    pub fn extension(self) -> &'static str {
        match self {
            ExportFormat::Osim => "osim",
            ExportFormat::Mjcf => "xml",
            ExportFormat::Urdf => "urdf",
        }
    }
}

impl std::fmt::Display for ExportFormat {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl serde::Serialize for ExportFormat {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

impl std::str::FromStr for ExportFormat {
    type Err = BackendError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        ExportFormat::ALL
            .into_iter()
            .find(|f| f.as_str() == s)
            .ok_or_else(|| BackendError::Unknown {
                kind: "export format".into(),
                name: s.to_string(),
                known: ExportFormat::ALL.map(ExportFormat::as_str).join(", "),
            })
    }
}

/// `--format`'s values are the formats' names ([`ExportFormat::as_str`]).
#[cfg(feature = "cli")]
impl clap::ValueEnum for ExportFormat {
    fn value_variants<'a>() -> &'a [Self] {
        &ExportFormat::ALL
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        Some(clap::builder::PossibleValue::new(self.as_str()))
    }
}

/// The error of an engine asked for a format it does not write: the
/// engines of this build that do, if any.
pub(crate) fn refused(format: ExportFormat) -> BackendError {
    let writers = crate::engines::engines_with(|c| c.exports.contains(&format));
    BackendError::Unsupported {
        what: match format {
            ExportFormat::Osim => "exports as an OpenSim model (osim)",
            ExportFormat::Mjcf => "exports as a MuJoCo model (mjcf)",
            ExportFormat::Urdf => "exports as a URDF (urdf)",
        },
        instead: if writers.is_empty() {
            "no engine of this build (see `trilimb list`)".into()
        } else {
            writers.join(" or ")
        },
    }
}

/// What an engine with capabilities `caps` checks before it writes `model`
/// in `format`: that it writes the format ([`refused`] if not), and that it
/// builds the limb ([`Capabilities::check_model`](crate::Capabilities::check_model)).
pub(crate) fn check(
    caps: &crate::Capabilities,
    format: ExportFormat,
    model: &crate::LimbModel,
) -> Result<(), BackendError> {
    if !caps.exports.contains(&format) {
        return Err(refused(format));
    }
    caps.check_model(model)
}

/// `text` escaped for an XML attribute or comment's content: the five
/// predefined entities, and `--` (which a comment may not hold) split.
pub(crate) fn xml_escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
        .replace('\'', "&apos;")
        .replace("--", "- -")
}
