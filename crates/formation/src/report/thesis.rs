//! What the thesis printed, as data: Table 7-5 (order of the formation error) with the statistic
//! each number stands for, Table 7-6 (seconds), the case-1 maxima of §7.1 and Table 7-7.
//!
//! Table 7-5's caption says "order of average total formation error", but its numbers are the
//! ones the text quotes for each case, and those are maxima, final levels or the best value of a
//! K_s sweep. [`Basis`] records which, with the sentence it comes from, so that our runs are
//! compared on the same footing.

use formation_core::method::MethodKind;

/// A statistic of a run's formation error (7.4) over its samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stat {
    /// The largest value.
    Max,
    /// The mean over every sample.
    Mean,
    /// The value at the last sample.
    Final,
}

impl Stat {
    /// Lower-case name as used in the tables.
    pub fn name(self) -> &'static str {
        match self {
            Stat::Max => "max",
            Stat::Mean => "mean",
            Stat::Final => "final",
        }
    }
}

/// What a number of Table 7-5 measures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Basis {
    /// The statistic of the run with the case's parameters (the scenario file's).
    Run(Stat),
    /// The smallest value of the statistic over the thesis's K_s sweep, `10 ≤ K_s ≤ ks_max`
    /// (the thesis quotes Method II at its best stiffness).
    BestKs {
        /// Statistic.
        stat: Stat,
        /// Upper end of the thesis's sweep.
        ks_max: f64,
    },
    /// The thesis reports that the method failed.
    Fails,
}

impl Basis {
    /// How the basis reads in the table.
    pub fn describe(self) -> String {
        match self {
            Basis::Run(s) => s.name().to_string(),
            Basis::BestKs { stat, ks_max } => format!("{}, best K_s ≤ {}", stat.name(), fmt_plain(ks_max)),
            Basis::Fails => "fails".to_string(),
        }
    }
}

/// `1500`, `10⁴`, `2×10⁵`: how parameter values are written in the report.
pub fn fmt_plain(v: f64) -> String {
    if v >= 1e4 && v.is_finite() {
        let e = v.log10().floor() as i32;
        let m = v / 10f64.powi(e);
        if (m - 1.0).abs() < 1e-9 {
            return format!("10{}", superscript(e));
        }
        if ((m * 10.0).round() - m * 10.0).abs() < 1e-6 {
            return format!("{}×10{}", (m * 10.0).round() / 10.0, superscript(e));
        }
    }
    if v >= 1.0 && v.fract() == 0.0 {
        format!("{v:.0}")
    } else {
        format!("{v}")
    }
}

/// An integer as Unicode superscript digits.
pub fn superscript(k: i32) -> String {
    const DIGITS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut s = String::new();
    if k < 0 {
        s.push('⁻');
    }
    for c in k.unsigned_abs().to_string().chars() {
        s.push(DIGITS[c.to_digit(10).unwrap_or(0) as usize]);
    }
    s
}

/// One entry of Table 7-5.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cell {
    /// Chapter 7 case study (1–4).
    pub case: u8,
    /// Method.
    pub method: MethodKind,
    /// The printed order, log10 (`None`: "−", the method failed).
    pub order: Option<i32>,
    /// What the number measures.
    pub basis: Basis,
    /// Where the text says so.
    pub source: &'static str,
}

use MethodKind::{Lagrange as I, Penalty as II, Projection as III};

/// Table 7-5, row by row.
pub const TABLE_7_5: [Cell; 12] = [
    Cell { case: 1, method: I, order: Some(-14), basis: Basis::Run(Stat::Max),
        source: "§7.1: \"maximum formation error … 3.3882×10⁻¹⁴ using method I\"" },
    Cell { case: 1, method: II, order: Some(-5), basis: Basis::BestKs { stat: Stat::Max, ks_max: 1e4 },
        source: "§7.1, Fig. 7-3: \"drops from maximum formation error of 3.87×10⁻² to 3.7571×10⁻⁵\" (K_s 10 → 10⁴)" },
    Cell { case: 1, method: III, order: Some(-9), basis: Basis::Run(Stat::Max),
        source: "§7.1: \"9.269×10⁻⁹ using method III with σ = 10\", the same for every σ (Fig. 7-4)" },
    Cell { case: 2, method: I, order: Some(-6), basis: Basis::Run(Stat::Max),
        source: "§7.2, Fig. 7-7: \"in the order of 10⁻⁶ using method I\"" },
    Cell { case: 2, method: II, order: Some(-3), basis: Basis::BestKs { stat: Stat::Max, ks_max: 1e3 },
        source: "§7.2: 10⁻² at K_s = 100 (Fig. 7-7), falling with K_s up to 1000 (Fig. 7-8)" },
    Cell { case: 2, method: III, order: Some(-7), basis: Basis::Run(Stat::Max),
        source: "§7.2, Fig. 7-7: \"the formation error of 10⁻⁷ can be achieved using method III\"" },
    Cell { case: 3, method: I, order: Some(-7), basis: Basis::Run(Stat::Final),
        source: "§7.3, Fig. 7-11(a): \"decrease about linearly after 4.5 second … and reached accuracy of 1×10⁻⁷\"" },
    Cell { case: 3, method: II, order: Some(-4), basis: Basis::BestKs { stat: Stat::Final, ks_max: 1500.0 },
        source: "§7.3, Fig. 7-12(a): \"increase K_s value from 10 to 1500 decreases the total formation error from 1×10⁻² to 1×10⁻⁴\"" },
    Cell { case: 3, method: III, order: Some(-15), basis: Basis::Run(Stat::Final),
        source: "§7.3, Fig. 7-11(c): \"reaches a relatively stable value at the order of 1×10⁻¹⁵\"" },
    Cell { case: 4, method: I, order: None, basis: Basis::Fails,
        source: "§7.4: \"this change of formation shape to a straight line cannot be performed using Method I\"" },
    Cell { case: 4, method: II, order: Some(-4), basis: Basis::BestKs { stat: Stat::Final, ks_max: 1500.0 },
        source: "§7.4, Fig. 7-14(a): \"as the value of K_s increases from 10 to 1500, the total error decrease from … 10⁻² to about 10⁻⁴\"" },
    Cell { case: 4, method: III, order: Some(-12), basis: Basis::Run(Stat::Final),
        source: "§7.4, Fig. 7-14(b): \"as value of σ increases from 10 to 100, the total error remain in an order of 10⁻¹²\"" },
];

/// Table 7-6: average computation time in seconds (MATLAB on a 1 GHz Pentium III), `None` where
/// the method failed. Case 2 used numeric gradients (App. A.2), the others analytic ones.
pub const TABLE_7_6: [(u8, [Option<f64>; 3]); 4] = [
    (1, [Some(38.21), Some(56.66), Some(101.07)]),
    (2, [Some(147.38), Some(145.27), Some(148.52)]),
    (3, [Some(24.27), Some(45.12), Some(159.62)]),
    (4, [None, Some(43.56), Some(85.67)]),
];

/// §7.3 gives 104.3 s for Method I in case 3, Table 7-6 gives 24.27 s.
pub const CASE3_METHOD_I_TEXT_SECONDS: f64 = 104.3;

/// §7.1's case-1 numbers: Method II's maxima at the ends of its K_s sweep, Method III's
/// σ-independent level, Method I's maximum.
pub const CASE1_I_MAX: f64 = 3.3882e-14;
/// (K_s, max formation error) of Method II, §7.1.
pub const CASE1_II_MAX: [(f64, f64); 2] = [(10.0, 3.87e-2), (1e4, 3.7571e-5)];
/// Method III's level for σ from 10 to 1000, §7.1.
pub const CASE1_III_LEVEL: f64 = 9.2699e-9;

/// The figures of one chapter 7 case's sweeps and the ranges they cover.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepFigure {
    /// Case (1–4).
    pub case: u8,
    /// The K_s figure and its range.
    pub ks_fig: &'static str,
    /// Range of K_s swept.
    pub ks_range: [f64; 2],
    /// The σ figure and its range.
    pub sigma_fig: &'static str,
    /// Range of σ swept.
    pub sigma_range: [f64; 2],
}

const fn sf(case: u8, ks_fig: &'static str, ks: f64, sigma_fig: &'static str, sigma: f64) -> SweepFigure {
    SweepFigure { case, ks_fig, ks_range: [10.0, ks], sigma_fig, sigma_range: [10.0, sigma] }
}

/// The thesis's sweep figures per chapter 7 case (every range starts at 10).
pub const SWEEP_FIGURES: [SweepFigure; 4] = [
    sf(1, "Fig. 7-3", 1e4, "Fig. 7-4", 1000.0),
    sf(2, "Fig. 7-8", 1000.0, "Fig. 7-9", 70.0),
    sf(3, "Fig. 7-12(a)", 1500.0, "Fig. 7-12(b)", 100.0),
    sf(4, "Fig. 7-14(a)", 1500.0, "Fig. 7-14(b)", 100.0),
];

/// What the thesis says its sweeps show, per case: (K_s, σ).
pub const SWEEP_CLAIMS: [(u8, &str, &str); 4] = [
    (
        1,
        "falls from 3.87×10⁻² (K_s = 10) to 3.76×10⁻⁵ (10⁴), rises again above 10⁴ (stiff equation)",
        "9.27×10⁻⁹ for every σ; σ changes only the rate of convergence",
    ),
    (2, "falls as K_s grows; rises again above K_s = 1000", "unchanged for σ from 10 to 70; rises above 70"),
    (3, "falls from 10⁻² (K_s = 10) to 10⁻⁴ (1500)", "10⁻¹⁵ for every σ; σ changes only the rate"),
    (4, "falls from 10⁻² (K_s = 10) to 10⁻⁴ (1500)", "10⁻¹² for σ from 10 to 100, rising to 10⁻⁸ above"),
];

/// Table 7-7, the thesis's verdicts: (aspect, [I, II, III]).
pub const TABLE_7_7: [(&str, [&str; 3]); 4] = [
    ("Accuracy", ["Moderate", "Poor", "Good"]),
    ("Computation speed", ["Moderate", "Good", "Poor"]),
    ("Decentralization", ["Poor", "Good", "Moderate"]),
    ("Ability to change formation", ["Poor", "Good", "Moderate"]),
];

/// The chapter 5 figures and what the thesis says they show: (scenario, figures, claim).
pub const CHAPTER5: [(&str, &str, &str); 6] = [
    ("ch5-case1", "Figs. 5-4, 5-5", "the robot avoids the obstacle and reaches the target"),
    (
        "ch5-case2",
        "Figs. 5-6, 5-7",
        "Ge–Cui's potential solves GNRON: the robot reaches a target close to an obstacle",
    ),
    ("ch5-case3", "Figs. 5-8, 5-9", "the robot reaches the target without colliding with the four obstacles"),
    (
        "ch5-case4",
        "Figs. 5-10, 5-11",
        "the unicycle points along the negative gradient and reaches the target",
    ),
    (
        "ch5-case5",
        "Fig. 5-12",
        "each robot follows the steepest descent and converges to the target, independently",
    ),
    (
        "ch5-case6",
        "Figs. 5-13 to 5-15",
        "the robots pass the obstacle; the formation error (5.17) against side 1 tends to √3 = 1.732",
    ),
];

/// The chapter 7 figures per case: (trajectory figure, its panel per method I/II/III — `None`
/// where the thesis has none — and the formation-error figure).
pub const CH7_FIGURES: [(&str, [Option<&str>; 3], &str); 4] = [
    ("Fig. 7-1", [Some("(b)"), Some("(c)"), Some("(d)")], "Fig. 7-2"),
    ("Fig. 7-6", [Some("(a)"), Some("(b)"), Some("(c)")], "Fig. 7-7"),
    ("Fig. 7-10", [Some("(a)"), Some("(b)"), Some("(c)")], "Fig. 7-11"),
    ("Fig. 7-13", [None, Some("(a)"), Some("(b)")], "Fig. 7-14"),
];
