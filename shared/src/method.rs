//! The grasp methods and policies by name, once. Requests and experiment files carry the
//! names as text (the wire bytes are the names), and everything that reads one parses it
//! here, so the list, its order and the error that names it cannot drift apart.

use std::fmt;
use std::str::FromStr;

/// A name that is not one of a list, with the list.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown {what} {name:?} (known: {})", known.join(", "))]
pub struct UnknownName {
    pub what: &'static str,
    pub name: String,
    pub known: &'static [&'static str],
}

/// The grasp methods: the paper's four, and an adaptive fusion beyond it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Method {
    /// The depth teacher alone (FC-GQCNN), max over grasp heights.
    FcGqcnn,
    /// The colour student; no grasp height (guarded descent).
    RgbSt,
    /// The colour-and-depth student; no grasp height (guarded descent).
    RgbdSt,
    /// The paper's late fusion: (teacher + RGB-ST) / 2 per cell and angle.
    RgbdM,
    /// Fusion weighted per cell by the depth validity around the grasp centre.
    Adaptive,
}

impl Method {
    /// Every method, in the order tables list them.
    pub const ALL: [Method; 5] = [Method::FcGqcnn, Method::RgbSt, Method::RgbdSt, Method::RgbdM, Method::Adaptive];
    /// Their names, in the same order.
    pub const NAMES: [&'static str; 5] = ["fc-gqcnn", "rgb-st", "rgbd-st", "rgbd-m", "adaptive"];

    pub const fn as_str(self) -> &'static str {
        Self::NAMES[self as usize]
    }
}

/// How one grasp is chosen from a method's dense scores.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PolicyName {
    /// The best-scoring grasp over the whole workspace.
    Argmax,
    /// The paper's: the best grasp in a random square crop, accepted at a threshold.
    RandomCrop,
}

impl PolicyName {
    pub const ALL: [PolicyName; 2] = [PolicyName::Argmax, PolicyName::RandomCrop];
    pub const NAMES: [&'static str; 2] = ["argmax", "random-crop"];

    pub const fn as_str(self) -> &'static str {
        Self::NAMES[self as usize]
    }
}

macro_rules! named {
    ($t:ty, $what:literal) => {
        impl FromStr for $t {
            type Err = UnknownName;
            fn from_str(s: &str) -> Result<Self, UnknownName> {
                Self::ALL.into_iter().find(|m| m.as_str() == s).ok_or_else(|| UnknownName {
                    what: $what,
                    name: s.into(),
                    known: &Self::NAMES,
                })
            }
        }

        impl fmt::Display for $t {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(self.as_str())
            }
        }
    };
}

named!(Method, "method");
named!(PolicyName, "policy");

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_name_parses_to_its_own_and_nothing_else_does() {
        for m in Method::ALL {
            assert_eq!(m.as_str().parse::<Method>(), Ok(m));
        }
        for p in PolicyName::ALL {
            assert_eq!(p.as_str().parse::<PolicyName>(), Ok(p));
        }
        assert_eq!(Method::NAMES, ["fc-gqcnn", "rgb-st", "rgbd-st", "rgbd-m", "adaptive"]);
        assert_eq!(PolicyName::NAMES, ["argmax", "random-crop"]);
        let e = "depth".parse::<Method>().expect_err("not a method");
        assert_eq!(e.to_string(), "unknown method \"depth\" (known: fc-gqcnn, rgb-st, rgbd-st, rgbd-m, adaptive)");
        let e = "greedy".parse::<PolicyName>().expect_err("not a policy");
        assert_eq!(e.to_string(), "unknown policy \"greedy\" (known: argmax, random-crop)");
    }
}
