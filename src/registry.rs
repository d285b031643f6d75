//! One macro, [`kinds!`](crate::registry::kinds), registers the kinds of each plug-in folder
//! (`control/`, `reference/`, `disturbance/`): from one line per kind, `"toml name" =>
//! Variant(file::Settings)`, it declares the kind's file as a module and writes the scenario
//! section's enum (serde, tagged by `kind`), the list of
//! the kinds' names, the lookups by name, the access to the chosen kind through the folder's trait,
//! and the description (a `choice` of the kind, then the chosen kind's own settings). So adding a
//! kind is its file plus one line; the folder's `mod.rs` shows a worked example.

/// Registers the kinds of a plug-in folder:
///
/// ```text
/// kinds! {
///     /// The scenario's `[reference]`: ...          (doc and attributes of the enum)
///     pub enum ReferenceSpec: dyn ReferenceKind;      (the enum, and the folder's trait)
///     names REFERENCE_KINDS, setting KIND;            (the list of names; the `kind` setting)
///     dispatch Reference::sample(&self, t: f64) -> ReferenceSample;   (the per-step method)
///     "helix" => Helix(helix::Helix),                 (one line per kind)
///     "hover" => Hover(hover::Hover),
/// }
/// ```
///
/// With `default "adp" in "controller";` after the setting, a section without a `kind` key means
/// that kind, and a parse error names the section and the kind. Instead of it,
/// `dispatch Reference::sample(&self, t: f64) -> ReferenceSample;` implements the folder's
/// per-step trait for the enum by a `match` on the kind (the step's hot path), and serde's tagged
/// enum reads the section (a `kind` is required). Each kind's file (`helix.rs` for `helix::Helix`) is
/// declared here as a public module of the folder; the folder's other files are declared by hand.
macro_rules! kinds {
    (
        $(#[$meta:meta])*
        pub enum $spec:ident: dyn $trait:ident;
        names $names:ident, setting $setting:ident;
        default $default:literal in $section:literal;
        $($kind:literal => $variant:ident($module:ident :: $ty:ident)),* $(,)?
    ) => {
        $crate::registry::kinds!(@common [$(#[$meta])*] $spec $trait $names $setting [];
            $($kind => $variant($module :: $ty)),*);

        impl $spec {
            /// Parses a kind's settings from the rest of the section's table.
            fn from_table(kind: &str, table: toml::Table) -> Result<Self, String> {
                match kind {
                    $($kind => toml::Value::Table(table)
                        .try_into::<$module::$ty>()
                        .map($spec::$variant)
                        .map_err(|e| e.to_string().trim_end().to_string()),)*
                    other => Err(format!(
                        "unknown {} kind \"{other}\"; known kinds: {}",
                        $section,
                        $names.join(", ")
                    )),
                }
            }
        }

        impl<'de> serde::Deserialize<'de> for $spec {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                use serde::de::Error;
                let mut table = toml::Table::deserialize(d)?;
                let kind = match table.remove("kind") {
                    None => $default.to_string(),
                    Some(toml::Value::String(s)) => s,
                    Some(other) => {
                        return Err(D::Error::custom(format!(
                            "kind must be one of {}, found {other}",
                            $names.join(", ")
                        )));
                    }
                };
                $spec::from_table(&kind, table).map_err(|e| {
                    D::Error::custom(format!("in [{}] (kind = \"{kind}\"): {e}", $section))
                })
            }
        }
    };
    (
        $(#[$meta:meta])*
        pub enum $spec:ident: dyn $trait:ident;
        names $names:ident, setting $setting:ident;
        dispatch $dtrait:ident :: $f:ident (&self, $arg:ident : $argty:ty) -> $ret:ty;
        $($kind:literal => $variant:ident($module:ident :: $ty:ident)),* $(,)?
    ) => {
        $crate::registry::kinds!(@common [$(#[$meta])*] $spec $trait $names $setting
            [serde::Deserialize]; $($kind => $variant($module :: $ty)),*);

        // The hot path (called every step) matches on the kind: no call through a vtable.
        impl $dtrait for $spec {
            #[inline]
            fn $f(&self, $arg: $argty) -> $ret {
                match self {
                    $($spec::$variant(k) => k.$f($arg),)*
                }
            }
        }
    };
    (@common [$($meta:tt)*] $spec:ident $trait:ident $names:ident $setting:ident [$($derive:path)?];
        $($kind:literal => $variant:ident($module:ident :: $ty:ident)),*
    ) => {
        $(pub mod $module;)*

        $($meta)*
        #[derive(Clone, Debug, PartialEq, serde::Serialize $(, $derive)?)]
        #[serde(tag = "kind")]
        pub enum $spec {
            $(
                #[doc = concat!("`kind = \"", $kind, "\"`")]
                #[serde(rename = $kind)]
                $variant($module::$ty),
            )*
        }

        /// The TOML names of every kind, in the order of the registry.
        pub const $names: &[&str] = &[$($kind),*];

        impl $spec {
            /// Short name of the kind.
            pub fn kind_name(&self) -> &'static str {
                match self {
                    $($spec::$variant(_) => $kind,)*
                }
            }
            /// The default settings of a kind, by its TOML name.
            pub fn default_of(kind: &str) -> Option<Self> {
                match kind {
                    $($kind => Some($spec::$variant(<$module::$ty>::default())),)*
                    _ => None,
                }
            }
            /// The chosen kind's own settings and behaviour.
            pub fn kind(&self) -> &dyn $trait {
                match self {
                    $($spec::$variant(k) => k,)*
                }
            }
            /// The chosen kind's own settings and behaviour, mutable.
            pub fn kind_mut(&mut self) -> &mut dyn $trait {
                match self {
                    $($spec::$variant(k) => k,)*
                }
            }
        }

        impl $crate::settings::Describe for $spec {
            fn describe(&mut self, v: &mut dyn $crate::settings::Visitor) {
                if let Some(kind) = v.choice(&$setting, self.kind_name(), $names)
                    && let Some(new) = $spec::default_of(kind)
                {
                    *self = new;
                }
                self.kind_mut().describe(v);
            }
        }
    };
}

pub(crate) use kinds;
