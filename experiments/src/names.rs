//! The names a command line takes, each checked when the line is parsed from the one list
//! of its kind (clap value parsers): the grasp sources, the catalogue's sets, the policies.

/// The grasp source named `truth` in experiment files and on the command line.
pub const TRUTH: &str = "truth";

/// The grasp sources a command line may name: every method, and the ground truth.
pub fn grasp_sources() -> clap::builder::PossibleValuesParser {
    let truth = std::iter::once(TRUTH);
    clap::builder::PossibleValuesParser::new(glint_shared::method::Method::NAMES.into_iter().chain(truth))
}

/// The catalogue's object sets by name.
pub fn sets() -> clap::builder::PossibleValuesParser {
    let names: Vec<String> = glint_shared::catalogue::Catalogue::standard().set_names().map(String::from).collect();
    clap::builder::PossibleValuesParser::new(names)
}

/// The grasp policies by name.
pub fn policies() -> clap::builder::PossibleValuesParser {
    clap::builder::PossibleValuesParser::new(glint_shared::method::PolicyName::NAMES)
}
