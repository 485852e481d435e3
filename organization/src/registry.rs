//! Every organizer by name: how to build it and its own tagged section of a scenario's
//! `[organization]` table.
//!
//! The command line (`--organizer NAME`), batches and their summaries iterate [`ORGANIZERS`], so
//! a new organizer is one file (the organizer, its config and its [`Registered`] impl) plus one
//! line in the `organizers!` list of `lib.rs` (docs/organization.md shows one).
//!
//! Layout of `[organization]` (see [`OrganizationConfig`]):
//!
//! ```toml
//! [organization.problem]      # problem (3), shared by every organizer and the negotiation
//! c1 = 1.0
//! [organization.force]        # the force-based organizer's own settings
//! hysteresis = 0.5
//! [organization.geometric]    # the baseline's (it has none)
//! ```
//!
//! The untagged layout of earlier scenario files, the force-based organizer's settings written
//! directly in `[organization]`, is read as `[organization.force]`; mixing both layouts is an
//! error.

use crate::organizer::{Organizer, OrganizerError};
use crate::problem::FormationParams;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::collections::BTreeMap;
use thiserror::Error;

/// The organizer whose settings an untagged `[organization]` table holds.
pub const UNTAGGED: &str = "force";

/// Key of the shared formation problem inside `[organization]`.
pub const PROBLEM_KEY: &str = "problem";

/// What a builder gets besides the organizer's own section.
#[derive(Debug, Clone, PartialEq)]
pub struct BuildContext {
    /// The robot whose organizer this is (decorrelates searches between robots).
    pub robot_id: u32,
    /// The run's seed.
    pub seed: u64,
    /// Problem (3) with the robots' force limit and spacing filled in.
    pub problem: FormationParams,
}

/// An organizer that can be chosen by name.
pub trait Registered: Organizer + Sized + 'static {
    /// Name on the command line, in run folders and summaries; also its section's key.
    const NAME: &'static str;
    /// One line for listings.
    const ABOUT: &'static str;
    /// Its section of `[organization]` (`serde(default, deny_unknown_fields)`, like every
    /// config).
    /// Serialized again, it shows what the parse kept of the section (a scenario's check that
    /// no array of it was cut, `scenario::exact`).
    type Config: DeserializeOwned + Serialize + Default;
    /// Checks the section's values (those not checked by parsing).
    fn validate(config: &Self::Config) -> Result<(), OrganizerError>;
    /// Builds the organizer from its section and the context.
    fn build(config: Self::Config, ctx: &BuildContext) -> Result<Self, OrganizerError>;
}

/// Builds one organizer from its section (`None`: the defaults).
type Builder = fn(Option<&toml::Table>, &BuildContext) -> Result<Box<dyn Organizer>, RegistryError>;

/// A registered organizer, type-erased: see [`register`].
pub struct Registration {
    name: &'static str,
    about: &'static str,
    check: fn(Option<&toml::Table>) -> Result<(), RegistryError>,
    held: fn(&toml::Table) -> Result<toml::Table, RegistryError>,
    build: Builder,
}

impl Registration {
    /// Its name (see [`Registered::NAME`]).
    pub fn name(&self) -> &'static str {
        self.name
    }

    /// Its one-line description.
    pub fn about(&self) -> &'static str {
        self.about
    }

    /// Its place in [`ORGANIZERS`] (display order, colours).
    pub fn index(&self) -> usize {
        ORGANIZERS
            .iter()
            .position(|r| r.name == self.name)
            .unwrap_or(ORGANIZERS.len())
    }

    /// Builds this organizer from its section of `config` (defaults when absent).
    pub fn build(
        &self,
        config: &OrganizationConfig,
        ctx: &BuildContext,
    ) -> Result<Box<dyn Organizer>, RegistryError> {
        (self.build)(config.section(self.name), ctx)
    }
}

impl std::fmt::Debug for Registration {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name)
    }
}

impl PartialEq for Registration {
    fn eq(&self, other: &Self) -> bool {
        self.name == other.name
    }
}

impl Eq for Registration {}

/// The [`Registration`] of `T`.
pub const fn register<T: Registered>() -> Registration {
    Registration {
        name: T::NAME,
        about: T::ABOUT,
        check: check_section::<T>,
        held: held_section::<T>,
        build: build_boxed::<T>,
    }
}

fn parse<T: Registered>(section: Option<&toml::Table>) -> Result<T::Config, RegistryError> {
    let Some(table) = section else {
        return Ok(T::Config::default());
    };
    toml::Value::Table(table.clone())
        .try_into()
        .map_err(|e: toml::de::Error| RegistryError::Section {
            organizer: T::NAME,
            message: e.message().to_string(),
        })
}

fn check_section<T: Registered>(section: Option<&toml::Table>) -> Result<(), RegistryError> {
    T::validate(&parse::<T>(section)?).map_err(|source| RegistryError::Invalid {
        organizer: T::NAME,
        source,
    })
}

/// The section as its config holds it, serialized again.
fn held_section<T: Registered>(section: &toml::Table) -> Result<toml::Table, RegistryError> {
    let config = parse::<T>(Some(section))?;
    match toml::Value::try_from(&config) {
        Ok(toml::Value::Table(t)) => Ok(t),
        Ok(_) => Err(RegistryError::Section {
            organizer: T::NAME,
            message: "the config does not serialize to a table".into(),
        }),
        Err(e) => Err(RegistryError::Section {
            organizer: T::NAME,
            message: e.to_string(),
        }),
    }
}

fn build_boxed<T: Registered>(
    section: Option<&toml::Table>,
    ctx: &BuildContext,
) -> Result<Box<dyn Organizer>, RegistryError> {
    let organizer =
        T::build(parse::<T>(section)?, ctx).map_err(|source| RegistryError::Invalid {
            organizer: T::NAME,
            source,
        })?;
    Ok(Box::new(organizer))
}

/// The registered organizer called `name`.
pub fn find(name: &str) -> Result<&'static Registration, RegistryError> {
    ORGANIZERS
        .iter()
        .find(|r| r.name == name)
        .ok_or_else(|| RegistryError::Unknown {
            name: name.to_string(),
            known: names().collect::<Vec<_>>().join(", "),
        })
}

/// The names of all registered organizers, in registration order.
pub fn names() -> impl Iterator<Item = &'static str> {
    ORGANIZERS.iter().map(|r| r.name)
}

/// The default organizer (the paper's, force-based).
pub fn default_organizer() -> &'static Registration {
    &ORGANIZERS[0]
}

/// What is wrong with an organizer's name or section.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RegistryError {
    /// No organizer has this name.
    #[error("no organizer is called {name:?} (registered: {known})")]
    Unknown {
        /// The name asked for.
        name: String,
        /// The registered names.
        known: String,
    },
    /// A section does not parse as its organizer's config.
    #[error("organization.{organizer}: {message}")]
    Section {
        /// The organizer.
        organizer: &'static str,
        /// The parser's message.
        message: String,
    },
    /// A section parses but a value is out of range.
    #[error("organization.{organizer}: {source}")]
    Invalid {
        /// The organizer.
        organizer: &'static str,
        /// What is wrong.
        source: OrganizerError,
    },
    /// The shared problem is out of range.
    #[error("organization.problem: {0}")]
    Problem(OrganizerError),
    /// `[organization]` is not laid out as documented.
    #[error("organization: {0}")]
    Layout(String),
}

/// A scenario's `[organization]` table: the shared formation problem and one section per
/// organizer, kept as TOML until an organizer is built from it (each organizer parses its own).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct OrganizationConfig {
    /// Problem (3) constants shared by every organizer (`f_max` and `d_min` are the scenario's
    /// `[robots]` values in a run).
    pub problem: FormationParams,
    sections: BTreeMap<String, toml::Table>,
}

impl OrganizationConfig {
    /// The section of organizer `name`, if the file has one.
    pub fn section(&self, name: &str) -> Option<&toml::Table> {
        self.sections.get(name)
    }

    /// Organizer `T`'s config: its section parsed, or the defaults.
    pub fn config<T: Registered>(&self) -> Result<T::Config, RegistryError> {
        parse::<T>(self.section(T::NAME))
    }

    /// Checks the shared problem and every section against its organizer's config.
    pub fn validate(&self) -> Result<(), RegistryError> {
        self.problem.validate().map_err(RegistryError::Problem)?;
        for (name, table) in &self.sections {
            (find(name)?.check)(Some(table))?;
        }
        Ok(())
    }

    /// The table as this config holds it, in the layout of `written` (the table it was read
    /// from): the problem and every section parsed and serialized again, so that what the parse
    /// dropped (an array cut to its field's length) shows as a difference.
    pub fn held_in_layout_of(&self, written: &toml::Table) -> Result<toml::Table, RegistryError> {
        let problem = toml::Value::try_from(&self.problem).map_err(|e| RegistryError::Section {
            organizer: PROBLEM_KEY,
            message: e.to_string(),
        })?;
        let mut held = toml::Table::new();
        let untagged = written.keys().all(|k| k == PROBLEM_KEY || find(k).is_err());
        for (name, section) in &self.sections {
            let t = (find(name)?.held)(section)?;
            if untagged && name == UNTAGGED {
                held.extend(t);
            } else {
                held.insert(name.clone(), toml::Value::Table(t));
            }
        }
        held.insert(PROBLEM_KEY.to_string(), problem);
        Ok(held)
    }

    /// Reads the table in either layout (see the module docs).
    pub fn from_table(mut table: toml::Table) -> Result<Self, RegistryError> {
        let problem = match table.remove(PROBLEM_KEY) {
            Some(v) => v
                .try_into()
                .map_err(|e: toml::de::Error| RegistryError::Section {
                    organizer: PROBLEM_KEY,
                    message: e.message().to_string(),
                })?,
            None => FormationParams::default(),
        };
        let (tagged, untagged): (Vec<_>, Vec<_>) =
            table.keys().cloned().partition(|k| find(k).is_ok());
        let mut sections = BTreeMap::new();
        if tagged.is_empty() {
            if !table.is_empty() {
                sections.insert(UNTAGGED.to_string(), table);
            }
        } else if untagged.is_empty() {
            for (name, value) in table {
                let toml::Value::Table(t) = value else {
                    return Err(RegistryError::Layout(format!(
                        "`{name}` must be a table ([organization.{name}])"
                    )));
                };
                if t.contains_key(PROBLEM_KEY) {
                    return Err(RegistryError::Layout(format!(
                        "problem (3) is shared by every organizer: write \
                         [organization.problem], not [organization.{name}.problem]"
                    )));
                }
                sections.insert(name, t);
            }
        } else {
            return Err(RegistryError::Layout(format!(
                "mixes organizer sections ({}) with untagged settings ({}); put those in \
                 [organization.{UNTAGGED}]",
                tagged.join(", "),
                untagged.join(", ")
            )));
        }
        Ok(Self { problem, sections })
    }
}

impl<'de> Deserialize<'de> for OrganizationConfig {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let table = toml::Table::deserialize(d)?;
        Self::from_table(table).map_err(serde::de::Error::custom)
    }
}

impl Serialize for OrganizationConfig {
    /// Always the tagged layout.
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(Some(1 + self.sections.len()))?;
        m.serialize_entry(PROBLEM_KEY, &self.problem)?;
        for (name, table) in &self.sections {
            m.serialize_entry(name, table)?;
        }
        m.end()
    }
}

/// Declares the organizer modules and registers their types, one line each:
/// `module => Type,` makes `pub mod module;` and puts `Type` into [`ORGANIZERS`] (the first
/// one is the default).
macro_rules! organizers {
    ($($module:ident => $ty:ident),+ $(,)?) => {
        $(pub mod $module;)+
        /// Every organizer that can be chosen by name, the default first.
        pub static ORGANIZERS: &[$crate::registry::Registration] =
            &[$($crate::registry::register::<$module::$ty>()),+];
    };
}
pub(crate) use organizers;

pub use crate::ORGANIZERS;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ForceBasedConfig, ForceBasedOrganizer};

    fn parse_toml(text: &str) -> Result<OrganizationConfig, RegistryError> {
        OrganizationConfig::from_table(toml::from_str(text).expect("valid TOML"))
    }

    fn ctx() -> BuildContext {
        BuildContext {
            robot_id: 2,
            seed: 9,
            problem: FormationParams {
                f_max: 4.0,
                ..Default::default()
            },
        }
    }

    #[test]
    fn every_organizer_is_found_by_its_name_and_builds_under_it() {
        assert!(!ORGANIZERS.is_empty());
        for (i, r) in ORGANIZERS.iter().enumerate() {
            assert_eq!(find(r.name()).unwrap(), r);
            assert_eq!(r.index(), i);
            let o = r.build(&OrganizationConfig::default(), &ctx()).unwrap();
            assert_eq!(o.name(), r.name());
        }
        assert_eq!(default_organizer().name(), "force");
        let e = find("forse").unwrap_err().to_string();
        assert!(e.contains("forse") && e.contains("force, geometric"), "{e}");
    }

    #[test]
    fn no_organizer_name_is_a_key_of_the_untagged_layout() {
        // The layouts are told apart by their keys: a name that were also a force-based setting
        // would make an untagged table ambiguous.
        let keys = toml::Value::try_from(ForceBasedConfig::default()).unwrap();
        for name in names() {
            assert!(keys.get(name).is_none(), "{name}");
        }
        assert!(keys.get(PROBLEM_KEY).is_some());
    }

    #[test]
    fn the_untagged_table_is_the_force_based_section() {
        let untagged = parse_toml("hysteresis = 0.5\n[problem]\nc1 = 2.0\n").unwrap();
        let tagged =
            parse_toml("[problem]\nc1 = 2.0\n[force]\nhysteresis = 0.5\n[geometric]\n").unwrap();
        for c in [&untagged, &tagged] {
            assert_eq!(c.problem.c1, 2.0);
            let f = c.config::<ForceBasedOrganizer>().unwrap();
            assert_eq!(f.hysteresis, 0.5);
            assert_eq!(f.restarts, ForceBasedConfig::default().restarts);
            c.validate().unwrap();
        }
        assert!(tagged.section("geometric").is_some());
        assert_eq!(parse_toml("").unwrap(), OrganizationConfig::default());
    }

    #[test]
    fn layout_and_section_errors_name_the_place() {
        let mixed = parse_toml("hysteresis = 0.5\n[geometric]\n").unwrap_err();
        assert!(
            mixed.to_string().contains("[organization.force]"),
            "{mixed}"
        );
        let nested = parse_toml("[force.problem]\nc1 = 2.0\n").unwrap_err();
        assert!(
            nested.to_string().contains("[organization.problem]"),
            "{nested}"
        );
        let typo = parse_toml("[force]\nhysteresys = 0.5\n")
            .unwrap()
            .validate();
        let typo = typo.unwrap_err().to_string();
        assert!(
            typo.contains("organization.force") && typo.contains("hysteresys"),
            "{typo}"
        );
        let range = parse_toml("[force]\nhysteresis = -1.0\n")
            .unwrap()
            .validate();
        assert!(range.unwrap_err().to_string().contains("hysteresis"));
        let extra = parse_toml("[geometric]\nspread = 1\n").unwrap().validate();
        assert!(
            extra
                .unwrap_err()
                .to_string()
                .contains("organization.geometric")
        );
        let problem = parse_toml("[problem]\nc1 = nan\n").unwrap().validate();
        assert!(
            problem
                .unwrap_err()
                .to_string()
                .contains("organization.problem")
        );
    }

    #[test]
    fn the_tagged_layout_round_trips() {
        let c = parse_toml("hysteresis = 0.5\n[problem]\nc2 = 3.0\n").unwrap();
        let text = toml::to_string(&c).unwrap();
        let back = parse_toml(&text).unwrap();
        assert_eq!(back, c, "{text}");
    }

    #[test]
    fn the_force_builder_takes_the_shared_problem_and_the_runs_seed() {
        let c = parse_toml("[force]\nhysteresis = 0.5\nseed = 77\n").unwrap();
        let o =
            ForceBasedOrganizer::build(c.config::<ForceBasedOrganizer>().unwrap(), &ctx()).unwrap();
        assert_eq!(o.config().problem, ctx().problem);
        assert_eq!((o.config().seed, o.config().hysteresis), (9, 0.5));
    }
}
