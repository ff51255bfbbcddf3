//! The seed's experiments (Sect. 4) as data: the model files, the parameters of Tables 2, 3
//! and 5, the reference trajectories, the step sizes, formulations and methods of each
//! figure, and what the seed's structural tables (Tables 1, 4, Sect. 4.4) report. `servo
//! paper` and the tests both read them from here, so that they run the same experiments;
//! running them (the compiler, the solver) and rendering them are theirs.
//!
//! One submodule per section: [`mass_on_car`] (Sect. 4.1), [`extended`] (Sect. 4.2),
//! [`chain`] (Sect. 4.3), and beyond the seed [`crane`]; the structural tables are here.

use servo_runtime::{FormulationKind, Method, Realization};

pub mod chain;
pub mod crane;
pub mod extended;
pub mod mass_on_car;

/// One fixed-step solve of an inverse model in a figure: the form, the method, the step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Solve {
    /// The formulation.
    pub kind: FormulationKind,
    /// The integration method.
    pub method: Method,
    /// The step Δt (s).
    pub dt: f64,
}

/// A model file of `models/`: the same text the macro (`servo_model!(file = ...)`), the CLI
/// and the tests compile.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ModelFile {
    /// The path from the workspace root, e.g. `models/chain.servo`.
    pub path: &'static str,
    /// The file's text.
    pub source: &'static str,
}

macro_rules! model_file {
    ($name:literal) => {
        ModelFile {
            path: concat!("models/", $name),
            source: include_str!(concat!("../../../models/", $name)),
        }
    };
}

/// The mass-on-car in minimal coordinates (Eqs. 4.2–4.5); its defaults are Table 2 with
/// α = 0.
pub const MASS_ON_CAR: ModelFile = model_file!("mass_on_car.servo");
/// The mass-on-car in redundant coordinates (Eqs. 4.8–4.17); defaults as [`MASS_ON_CAR`].
pub const MASS_ON_CAR_REDUNDANT: ModelFile = model_file!("mass_on_car_redundant.servo");
/// The extended mass-on-car (Eqs. 4.21–4.25); its defaults are Table 3 with d1 = d2 = 0
/// and α = 0.
pub const MASS_ON_CAR_EXTENDED: ModelFile = model_file!("mass_on_car_extended.servo");
/// The mass-on-car with a lever output beyond mass 2 (beyond the seed): non-minimum phase,
/// zeros 5 and −1 at its defaults.
pub const MASS_ON_CAR_LEVER: ModelFile = model_file!("mass_on_car_lever.servo");
/// The f-mass chain (Eqs. 4.54–4.62), `const f = 2`; its defaults are Table 5.
pub const CHAIN: ModelFile = model_file!("chain.servo");
/// The planar overhead crane in redundant coordinates (beyond the seed).
pub const CRANE: ModelFile = model_file!("crane.servo");
/// The same crane in minimal coordinates (trolley, rope length, rope angle), in
/// `models/large/`: its trigonometric derivation is still large (seconds to compile in
/// release), so the tests that compile every file of `models/` through the macro and the
/// fuzzer leave it out; the CLI and the tape compile it.
pub const CRANE_MINIMAL: ModelFile = model_file!("large/crane_minimal.servo");

/// An actuator model of Sect. 4.4 and the relative degree the seed gives it (the index is
/// one more).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Actuator {
    /// The name, with the seed's equation.
    pub name: &'static str,
    /// The model file.
    pub model: ModelFile,
    /// The relative degree r of Sect. 4.4.
    pub relative_degree: usize,
}

/// Sect. 4.4: the force actuator (Eq. 4.79, r = 2) and the velocity actuators of order 0
/// (Eq. 4.81, r = 1), 1 (Eq. 4.83, r = 2) and 2 (Eq. 4.87, r = 3: as the text means it,
/// with the lag on the velocity; as printed, on the position, it would have r = 2).
pub const ACTUATORS: [Actuator; 4] = [
    Actuator {
        name: "force (Eq. 4.79)",
        model: model_file!("actuator_force.servo"),
        relative_degree: 2,
    },
    Actuator {
        name: "velocity, zero order (Eq. 4.81)",
        model: model_file!("actuator_velocity0.servo"),
        relative_degree: 1,
    },
    Actuator {
        name: "velocity, first order (Eq. 4.83)",
        model: model_file!("actuator_velocity1.servo"),
        relative_degree: 2,
    },
    Actuator {
        name: "velocity, second order (Eq. 4.87, lag on the velocity)",
        model: model_file!("actuator_velocity2.servo"),
        relative_degree: 3,
    },
];

/// One row of the seed's structural tables (Tables 1 and 4): where the model is taken and
/// what the seed reports there.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StructureCase {
    /// The seed's case (1: α = 90°, 2: 0° < α < 90°, 3: α = 0°).
    pub case: u8,
    /// The angle column, with the angle taken for case 2.
    pub angle: &'static str,
    /// α as an exact constant (a parameter value for the compiler).
    pub alpha: &'static str,
    /// The damping column, with the value taken for d > 0.
    pub damping: &'static str,
    /// The damper coefficient d (Table 1) or d1 = d2 (Table 4) as an exact constant.
    pub d: &'static str,
    /// P = H M⁻¹ B at the equilibrium, exact: Eq. 4.6 at m1 = m2 = 1 (Table 1); 0 for every
    /// α in Sect. 4.2 (Table 4).
    pub p: &'static str,
    /// Orthogonal (P regular) or tangential (P = 0), Sects. 4.1, 4.2.
    pub realization: Realization,
    /// The relative degree r.
    pub relative_degree: usize,
    /// The DAE index (r + 1 in every case).
    pub index: usize,
    /// The dimension of the internal dynamics, 2n − r; `None`: differentially flat.
    pub internal: Option<usize>,
}

const fn row(
    case: u8,
    damped: bool,
    p: &'static str,
    relative_degree: usize,
    internal: Option<usize>,
    table_4: bool,
) -> StructureCase {
    StructureCase {
        case,
        angle: match case {
            1 => "alpha = 90°",
            2 => "0° < alpha < 90° (45°)",
            _ => "alpha = 0°",
        },
        alpha: match case {
            1 => "pi/2",
            2 => "pi/4",
            _ => "0",
        },
        damping: match (table_4, damped) {
            (false, true) => "d = 1 > 0",
            (false, false) => "d = 0",
            (true, true) => "d_i = 1 > 0",
            (true, false) => "d_i = 0",
        },
        d: if damped { "1" } else { "0" },
        p,
        realization: if case == 3 || table_4 {
            Realization::Tangential
        } else {
            Realization::Orthogonal
        },
        relative_degree,
        index: relative_degree + 1,
        internal,
    }
}

/// Table 1 (Sect. 4.1), the mass-on-car at Table 2 (m1 = m2 = 1): P from Eq. 4.6,
/// sin²α/(m1 + m2 sin²α), is 1/2 at 90° and 1/3 at 45° (orthogonal, r = 2, internal
/// dynamics 2n − r = 2), 0 at 0° (tangential). At 0°, m2 z̈ = −(k s1 + d ṡ1): with d > 0 the
/// input enters at z⃛ (r = 3, s1 first-order internal dynamics); with d = 0,
/// s1 = −m2 z̈/k and F needs z⁽⁴⁾ (r = 4, flat, Eq. 4.7).
pub const TABLE_1: [StructureCase; 6] = [
    row(1, true, "1/2", 2, Some(2), false),
    row(1, false, "1/2", 2, Some(2), false),
    row(2, true, "1/3", 2, Some(2), false),
    row(2, false, "1/3", 2, Some(2), false),
    row(3, true, "0", 3, Some(1), false),
    row(3, false, "0", 4, None, false),
];

/// Table 4 (Sect. 4.2), the extended mass-on-car at Table 3 with d1 = d2 = d, P = 0
/// throughout (tangential). Cases 1, 2 (90°, 45°): r = 3 damped (F = F(ṡ1), ṡ1 from z̈,
/// Eq. 4.31), r = 4 undamped (s1 algebraic in z̈, Eqs. 4.35, 4.43); case 3 (0°): r = 4
/// damped, r = 6 undamped (flat, Eqs. 4.50–4.53). Internal dimension 2n − r = 6 − r.
pub const TABLE_4: [StructureCase; 6] = [
    row(1, true, "0", 3, Some(3), true),
    row(1, false, "0", 4, Some(2), true),
    row(2, true, "0", 3, Some(3), true),
    row(2, false, "0", 4, Some(2), true),
    row(3, true, "0", 4, Some(2), true),
    row(3, false, "0", 6, None, true),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tables_are_consistent() {
        // n = 2 coordinates in Table 1, 3 in Table 4: internal = 2n − r unless flat (r = 2n).
        for (table, n) in [(&TABLE_1, 2), (&TABLE_4, 3)] {
            for c in table {
                assert_eq!(c.index, c.relative_degree + 1, "{c:?}");
                assert_eq!(c.internal.unwrap_or(0), 2 * n - c.relative_degree, "{c:?}");
                assert_eq!(c.internal.is_none(), c.relative_degree == 2 * n, "{c:?}");
                assert_eq!(
                    c.realization == Realization::Tangential,
                    c.p == "0",
                    "{c:?}"
                );
            }
        }
    }

    #[test]
    fn model_files_are_the_files_in_models() {
        for m in [
            MASS_ON_CAR,
            MASS_ON_CAR_REDUNDANT,
            MASS_ON_CAR_EXTENDED,
            CHAIN,
        ]
        .into_iter()
        .chain(ACTUATORS.map(|a| a.model))
        {
            let path = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
            let text = std::fs::read_to_string(format!("{path}/{}", m.path)).unwrap();
            assert_eq!(text, m.source, "{}", m.path);
        }
    }
}
