//! The machinery behind the one declaration of every setting: the [`Value`] trait (how a
//! setting's type takes a flag and a file value), where a value came from, range checks that
//! name the flag or the file's key, and the `settings!` macro that turns one line per setting
//! into the flags, the file keys, the merge and the reload report.

use std::fmt::Display;
use std::ops::RangeInclusive;
use std::path::Path;
use std::str::FromStr;

use clap::{Arg, ArgAction, ArgMatches};
use serde::de::DeserializeOwned;

use super::SettingsError;

/// Whether a changed setting takes effect at a reload (SIGHUP) or only at a restart.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Applies {
    /// New connections get it after a reload.
    Reload,
    /// Only a restart applies it (sockets, threads, the log sink).
    Restart,
}

/// Where a setting's value came from, for its error text.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Source {
    /// Neither the flag nor the file: the default.
    #[default]
    Default,
    /// The command line.
    Flag,
    /// The file.
    File,
}

/// A setting's key, as the flag (`--max-clients`) and the file (`max-clients`) write it.
pub fn key(field: &str) -> String {
    field.replace('_', "-")
}

/// One value of a flag or a list: parsed from text on the command line, deserialized from
/// the file, and shown in help and errors.
pub trait Scalar:
    FromStr<Err: Display> + DeserializeOwned + Display + Clone + PartialEq + Send + Sync + 'static
{
}

/// How a setting's type takes its flag and its file value. A type without a flag (a table,
/// only written in the file) implements `from_file` and `show` alone.
pub trait Value: Sized + Clone + PartialEq {
    /// Whether the setting has a flag.
    const FLAG: bool = false;
    /// What the flag takes: one value (`value_name`), a value per repetition, or none.
    fn arg(arg: Arg, _value_name: &'static str) -> Arg {
        arg
    }
    /// The flag's value, if it was given.
    fn from_flag(_matches: &ArgMatches, _key: &str) -> Result<Option<Self>, String> {
        Ok(None)
    }
    /// The value the file gives.
    fn from_file(value: toml::Value) -> Result<Self, String>;
    /// How a value reads in help and in the reload report.
    fn show(&self) -> String;
}

/// The parser of a scalar's flag text.
pub(crate) fn parser<T: Scalar>() -> clap::builder::ValueParser {
    clap::builder::ValueParser::new(|text: &str| T::from_str(text).map_err(|e| e.to_string()))
}

/// A file value as `T`, or what is wrong with it.
pub(crate) fn file_value<T: DeserializeOwned>(value: toml::Value) -> Result<T, String> {
    value
        .try_into()
        .map_err(|e: toml::de::Error| e.message().trim().to_string())
}

/// Implements [`Value`] for types that are one scalar each.
macro_rules! scalars {
    ($($t:ty),+ $(,)?) => {$(
        impl $crate::settings::declare::Scalar for $t {}
        impl $crate::settings::declare::Value for $t {
            const FLAG: bool = true;
            fn arg(arg: clap::Arg, value_name: &'static str) -> clap::Arg {
                arg.action(clap::ArgAction::Set)
                    .value_name(value_name)
                    .value_parser($crate::settings::declare::parser::<$t>())
            }
            fn from_flag(matches: &clap::ArgMatches, key: &str) -> Result<Option<Self>, String> {
                Ok(matches.get_one::<$t>(key).cloned())
            }
            fn from_file(value: toml::Value) -> Result<Self, String> {
                $crate::settings::declare::file_value(value)
            }
            fn show(&self) -> String {
                self.to_string()
            }
        }
    )+};
}

pub(crate) use scalars;

scalars!(usize, u32, u64, String, std::net::SocketAddr);

impl Value for std::path::PathBuf {
    const FLAG: bool = true;
    fn arg(arg: Arg, value_name: &'static str) -> Arg {
        arg.action(ArgAction::Set)
            .value_name(value_name)
            .value_parser(clap::value_parser!(std::path::PathBuf))
    }
    fn from_flag(matches: &ArgMatches, key: &str) -> Result<Option<Self>, String> {
        Ok(matches.get_one::<std::path::PathBuf>(key).cloned())
    }
    fn from_file(value: toml::Value) -> Result<Self, String> {
        file_value(value)
    }
    fn show(&self) -> String {
        self.display().to_string()
    }
}

/// A switch: `--sim` on the command line, `sim = true` in the file.
impl Value for bool {
    const FLAG: bool = true;
    fn arg(arg: Arg, _value_name: &'static str) -> Arg {
        arg.action(ArgAction::SetTrue)
    }
    fn from_flag(matches: &ArgMatches, key: &str) -> Result<Option<Self>, String> {
        Ok(matches.get_flag(key).then_some(true))
    }
    fn from_file(value: toml::Value) -> Result<Self, String> {
        file_value(value)
    }
    fn show(&self) -> String {
        if *self { "on" } else { "off" }.to_string()
    }
}

/// A setting that may be left unset.
impl<T: Value> Value for Option<T> {
    const FLAG: bool = T::FLAG;
    fn arg(arg: Arg, value_name: &'static str) -> Arg {
        T::arg(arg, value_name)
    }
    fn from_flag(matches: &ArgMatches, key: &str) -> Result<Option<Self>, String> {
        Ok(T::from_flag(matches, key)?.map(Some))
    }
    fn from_file(value: toml::Value) -> Result<Self, String> {
        T::from_file(value).map(Some)
    }
    fn show(&self) -> String {
        self.as_ref().map_or_else(|| "none".to_string(), T::show)
    }
}

/// A list: the flag repeated, an array in the file.
impl<T: Scalar> Value for Vec<T> {
    const FLAG: bool = true;
    fn arg(arg: Arg, value_name: &'static str) -> Arg {
        arg.action(ArgAction::Append)
            .value_name(value_name)
            .value_parser(parser::<T>())
    }
    fn from_flag(matches: &ArgMatches, key: &str) -> Result<Option<Self>, String> {
        Ok(matches
            .get_many::<T>(key)
            .map(|values| values.cloned().collect()))
    }
    fn from_file(value: toml::Value) -> Result<Self, String> {
        file_value(value)
    }
    fn show(&self) -> String {
        self.iter().map(T::to_string).collect::<Vec<_>>().join(", ")
    }
}

/// A value with a range: what is compared, and how it reads.
pub trait Ranged {
    /// The number the range is written in.
    type Inner: PartialOrd + Display;
    /// The number, if there is one to check (an unset setting has none).
    fn inner(&self) -> Option<Self::Inner>;
}

macro_rules! ranged {
    ($($t:ty),+) => {$(
        impl Ranged for $t {
            type Inner = $t;
            fn inner(&self) -> Option<$t> {
                Some(*self)
            }
        }
    )+};
}

ranged!(usize, u32, u64);

impl<T: Ranged> Ranged for Option<T> {
    type Inner = T::Inner;
    fn inner(&self) -> Option<T::Inner> {
        self.as_ref().and_then(Ranged::inner)
    }
}

/// A range as the texts write it: `1..4096`.
pub fn show_range<T: Display>(range: &RangeInclusive<T>) -> String {
    format!("{}..{}", range.start(), range.end())
}

/// `value`, unless it is outside `range`: then the error names the flag or the file's key.
pub fn check_range<T: Ranged>(
    key: &str,
    value: &T,
    from: Source,
    path: Option<&Path>,
    range: &RangeInclusive<T::Inner>,
) -> Result<(), SettingsError> {
    let Some(inner) = value.inner() else {
        return Ok(());
    };
    if range.contains(&inner) {
        return Ok(());
    }
    let range = show_range(range);
    Err(SettingsError::Invalid(match (from, path) {
        (Source::File, Some(path)) => {
            format!("{}: {key} = {inner} is outside {range}", path.display())
        }
        _ => format!("--{key} {inner} is outside {range}"),
    }))
}

/// What one setting is, for its help text, the man page of the file and the README.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Declared {
    /// The key: `--KEY` and `KEY =`.
    pub key: String,
    /// What it does.
    pub help: String,
    /// The placeholder of its value, e.g. `N`.
    pub value_name: &'static str,
    /// Its default as help shows it.
    pub default: String,
    /// Its range, if it has one.
    pub range: Option<String>,
    /// Whether a reload applies it.
    pub applies: Applies,
    /// Whether it has a flag (some are only in the file).
    pub flag: bool,
}

impl Declared {
    /// The flag's help: what it does, its range, its default.
    pub fn flag_help(&self) -> String {
        let range = self
            .range
            .as_ref()
            .map(|r| format!(" [range: {r}]"))
            .unwrap_or_default();
        let restart = match self.applies {
            Applies::Reload => "",
            Applies::Restart => " [a restart applies it]",
        };
        format!("{}{range} [default: {}]{restart}", self.help, self.default)
    }
}

/// A doc comment's lines as one paragraph.
pub fn paragraph(lines: &[&str]) -> String {
    lines
        .iter()
        .map(|l| l.trim())
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
}

/// Declares every setting once. A line is
/// `name: Type = default [=> "shown"], "VALUE", Reload|Restart [, in lo..=hi];` under its doc
/// comment; the macro writes the [`Config`](super::Config) struct, the values given by
/// flags or the file ([`Given`](super::Given)), where each came from
/// ([`Sources`](super::Sources)), the merge with its range checks, the flags, the declared
/// table, and which settings differ between two.
macro_rules! settings {
    ($(
        $(#[doc = $doc:literal])+
        $name:ident : $ty:ty = $default:expr $(=> $shown:literal)?, $vn:literal, $applies:ident $(, in $range:expr)?;
    )+) => {
        /// The daemon's settings, resolved: flags over the file over the defaults.
        #[derive(Debug, Clone, PartialEq)]
        pub struct Config {
            $( $(#[doc = $doc])+ pub $name: $ty, )+
        }

        impl Default for Config {
            fn default() -> Config {
                Config { $( $name: $default, )+ }
            }
        }

        /// The settings one source gives: the flags, or the file.
        #[derive(Debug, Clone, Default)]
        pub struct Given {
            $( $(#[doc = $doc])+ pub $name: Option<$ty>, )+
        }

        /// Where each setting's value came from.
        #[derive(Debug, Clone, Copy, Default)]
        pub struct Sources {
            $( #[doc = concat!("Where `", stringify!($name), "` came from.")] pub $name: $crate::settings::declare::Source, )+
        }

        impl Given {
            /// The settings the command line gives.
            pub fn from_matches(matches: &clap::ArgMatches) -> Result<Given, SettingsError> {
                use $crate::settings::declare::{key, Value};
                Ok(Given {
                    $( $name: <$ty as Value>::from_flag(matches, &key(stringify!($name)))
                        .map_err(|e| SettingsError::Invalid(format!("--{}: {e}", key(stringify!($name)))))?, )+
                })
            }

            /// The settings a file gives: `table` is its keys with where each value is, `at`
            /// says where a span is (for the error of a value that is wrong).
            pub fn from_table(
                mut table: std::collections::BTreeMap<String, toml::Spanned<toml::Value>>,
                at: impl Fn(std::ops::Range<usize>, &str, String) -> SettingsError,
            ) -> Result<Given, SettingsError> {
                use $crate::settings::declare::{key, Value};
                let mut given = Given::default();
                $(
                    let k = key(stringify!($name));
                    if let Some(value) = table.remove(&k) {
                        let span = value.span();
                        given.$name = Some(<$ty as Value>::from_file(value.into_inner())
                            .map_err(|e| at(span, &k, e))?);
                    }
                )+
                if let Some((unknown, value)) = table.into_iter().next() {
                    return Err(at(value.span(), &unknown, "not a setting of bsproxy (bsproxy.toml(5) lists them)".to_string()));
                }
                Ok(given)
            }
        }

        impl Config {
            /// The flags' values over the file's over the defaults, each range checked.
            pub fn merge(
                flags: Given,
                file: Given,
                path: Option<&std::path::Path>,
            ) -> Result<(Config, Sources), SettingsError> {
                use $crate::settings::declare::Source;
                let defaults = Config::default();
                let mut sources = Sources::default();
                let settings = Config {
                    $( $name: match (flags.$name, file.$name) {
                        (Some(v), _) => { sources.$name = Source::Flag; v }
                        (None, Some(v)) => { sources.$name = Source::File; v }
                        (None, None) => defaults.$name,
                    }, )+
                };
                $( $(
                    $crate::settings::declare::check_range(
                        &$crate::settings::declare::key(stringify!($name)),
                        &settings.$name,
                        sources.$name,
                        path,
                        &$range,
                    )?;
                )? )+
                Ok((settings, sources))
            }

            /// `new` as a reload puts it in force: every setting a reload does not apply (the
            /// declaration says `Restart`) keeps the value in force, so a restart-only setting
            /// changes at a restart and nowhere else.
            pub fn reloaded(&self, mut new: Config) -> Config {
                $(
                    if $crate::settings::declare::Applies::$applies
                        == $crate::settings::declare::Applies::Restart
                    {
                        new.$name = self.$name.clone();
                    }
                )+
                new
            }

            /// The settings whose values differ, by key, with whether a reload applies each.
            pub fn differences(&self, new: &Config) -> Vec<(String, $crate::settings::declare::Applies)> {
                let mut changed = Vec::new();
                $(
                    if self.$name != new.$name {
                        changed.push((
                            $crate::settings::declare::key(stringify!($name)),
                            $crate::settings::declare::Applies::$applies,
                        ));
                    }
                )+
                changed
            }
        }

        /// Every setting as declared: key, help, default, range, and what applies it.
        pub fn declared() -> Vec<$crate::settings::declare::Declared> {
            use $crate::settings::declare::{key, paragraph, show_range, Declared, Value};
            let defaults = Config::default();
            vec![$(
                Declared {
                    key: key(stringify!($name)),
                    help: paragraph(&[$($doc),+]),
                    value_name: $vn,
                    default: {
                        let shown: Option<&str> = None $(.or(Some($shown)))?;
                        shown.map_or_else(|| defaults.$name.show(), str::to_string)
                    },
                    range: None $(.or(Some(show_range(&$range))))?,
                    applies: $crate::settings::declare::Applies::$applies,
                    flag: <$ty as Value>::FLAG,
                },
            )+]
        }

        /// The flags of every setting that has one, with help from its declaration.
        pub fn flags() -> Vec<clap::Arg> {
            use $crate::settings::declare::Value;
            let mut declared = declared().into_iter();
            let mut args = Vec::new();
            $(
                if let Some(d) = declared.next().filter(|d| d.flag) {
                    let arg = clap::Arg::new(d.key.clone())
                        .long(d.key.clone())
                        .help(d.flag_help());
                    args.push(<$ty as Value>::arg(arg, d.value_name));
                }
            )+
            args
        }
    };
}

pub(crate) use settings;
