//! The schema of every config key: its unit, allowed values and one-line meaning, written
//! once per section and read both by the section's validator and by `prehension-rs config
//! --doc`, so that a range cannot be documented one way and checked another.

use crate::error::{config_err, Result};

/// The values a key allows. The numeric kinds are checked by [`SectionSpec`]'s helpers; a
/// [`Allowed::Rule`] is checked by the section's own code and only described here.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Allowed {
    /// Any finite number.
    Finite,
    /// A finite number > 0.
    Positive,
    /// A finite number >= 0.
    NonNegative,
    /// A finite number in (0, hi].
    PositiveAtMost(f64),
    /// A finite number in [0, hi].
    NonNegativeAtMost(f64),
    /// A finite number in [lo, hi].
    Within(f64, f64),
    /// A pair `[lo, hi]` of finite numbers with lo <= hi.
    Ordered,
    /// A pair `[lo, hi]` with lo <= hi, both in the given closed range.
    OrderedWithin(f64, f64),
    /// An integer in [lo, hi].
    Int(u64, u64),
    /// An integer >= lo.
    IntAtLeast(u64),
    /// `true` or `false`.
    Bool,
    /// One of these names.
    OneOf(&'static [&'static str]),
    /// A rule in words, checked by the section's validator.
    Rule(&'static str),
}

impl Allowed {
    /// The allowed values in words, as `config --doc` prints them.
    pub fn describe(&self) -> String {
        match *self {
            Allowed::Finite => "any finite number".into(),
            Allowed::Positive => "> 0".into(),
            Allowed::NonNegative => ">= 0".into(),
            Allowed::PositiveAtMost(hi) => format!("(0, {hi}]"),
            Allowed::NonNegativeAtMost(hi) => format!("[0, {hi}]"),
            Allowed::Within(lo, hi) => format!("[{lo}, {hi}]"),
            Allowed::Ordered => "[lo, hi] with lo <= hi".into(),
            Allowed::OrderedWithin(lo, hi) => {
                format!("[lo, hi] with lo <= hi, each in [{lo}, {hi}]")
            }
            Allowed::Int(lo, hi) => format!("integer in [{lo}, {hi}]"),
            Allowed::IntAtLeast(lo) => format!("integer >= {lo}"),
            Allowed::Bool => "true or false".into(),
            Allowed::OneOf(names) => format!("one of {}", names.join(", ")),
            Allowed::Rule(words) => words.into(),
        }
    }
}

/// One key of a section.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldSpec {
    /// The key's name inside its section.
    pub name: &'static str,
    /// Its unit (`m`, `s`, `deg`...), or `""` for a pure number, a switch or a name.
    pub unit: &'static str,
    /// The values it allows on its own.
    pub allowed: Allowed,
    /// A rule that ties it to other keys, in words (`""`: none).
    pub also: &'static str,
    /// Why the bound is what it is, appended to its error message (`""`: nothing).
    pub why: &'static str,
    /// What it means, in one line.
    pub meaning: &'static str,
}

impl FieldSpec {
    /// A key with no cross-key rule.
    pub const fn new(
        name: &'static str,
        unit: &'static str,
        allowed: Allowed,
        meaning: &'static str,
    ) -> Self {
        Self { name, unit, allowed, also: "", why: "", meaning }
    }

    /// The same key with a rule that ties it to other keys.
    pub const fn also(self, also: &'static str) -> Self {
        Self { also, ..self }
    }

    /// The same key with the reason for its bound, shown in its error message.
    pub const fn why(self, why: &'static str) -> Self {
        Self { why, ..self }
    }

    /// Checks a number against [`Self::allowed`]; the error names `key`.
    pub(crate) fn check_f64(&self, key: &str, v: f64) -> Result<()> {
        let fail = |allowed: &str| Err(config_err(key, Shown(v), allowed));
        if !v.is_finite() {
            return fail("must be a finite number");
        }
        match self.allowed {
            Allowed::Positive if v <= 0.0 => fail("must be > 0"),
            Allowed::NonNegative if v < 0.0 => fail("must be >= 0"),
            Allowed::PositiveAtMost(_) if v <= 0.0 => fail("must be > 0"),
            Allowed::PositiveAtMost(hi) if v > hi => fail(&format!("must be in (0, {hi}]")),
            Allowed::NonNegativeAtMost(_) if v < 0.0 => fail("must be >= 0"),
            Allowed::NonNegativeAtMost(hi) if v > hi => fail(&format!("must be in [0, {hi}]")),
            Allowed::Within(lo, hi) | Allowed::OrderedWithin(lo, hi) if !(lo..=hi).contains(&v) => {
                fail(&format!("must be in [{lo}, {hi}]"))
            }
            _ => Ok(()),
        }
    }

    /// Checks an integer against [`Self::allowed`]; the error names `key`.
    pub(crate) fn check_int(&self, key: &str, v: u64) -> Result<()> {
        let why = if self.why.is_empty() { String::new() } else { format!(" ({})", self.why) };
        match self.allowed {
            Allowed::Int(lo, hi) if !(lo..=hi).contains(&v) => {
                Err(config_err(key, v, &format!("must be an integer in [{lo}, {hi}]{why}")))
            }
            Allowed::IntAtLeast(lo) if v < lo => {
                Err(config_err(key, v, &format!("must be an integer >= {lo}{why}")))
            }
            _ => Ok(()),
        }
    }
}

/// A section of the config (`[physics]`, `[scene]`...): its keys in the order of its struct.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectionSpec {
    /// The section's table name.
    pub name: &'static str,
    /// What it holds, in one line.
    pub meaning: &'static str,
    /// Its keys.
    pub fields: &'static [FieldSpec],
}

impl SectionSpec {
    /// The spec of key `name`. Every validator asks only for keys of its own table, which
    /// the tests run through with the defaults, so a missing one is a bug caught there.
    pub fn field(&self, name: &str) -> &FieldSpec {
        self.fields
            .iter()
            .find(|f| f.name == name)
            .unwrap_or_else(|| panic!("{}.{name} has no FieldSpec", self.name))
    }

    /// Checks the number at key `name`.
    pub(crate) fn f64(&self, name: &str, v: f64) -> Result<()> {
        self.field(name).check_f64(&format!("{}.{name}", self.name), v)
    }

    /// Checks element `i` of the array at key `name` (the error names `name[i]`).
    pub(crate) fn f64_at(&self, name: &str, i: usize, v: f64) -> Result<()> {
        self.field(name).check_f64(&format!("{}.{name}[{i}]", self.name), v)
    }

    /// Checks every element of the array at key `name` (the error names the array).
    pub(crate) fn f64_each(&self, name: &str, vs: &[f64]) -> Result<()> {
        vs.iter().try_for_each(|&v| self.f64(name, v))
    }

    /// Checks the integer at key `name`.
    pub(crate) fn int(&self, name: &str, v: u64) -> Result<()> {
        self.field(name).check_int(&format!("{}.{name}", self.name), v)
    }

    /// Checks element `i` of the integer array at key `name`.
    pub(crate) fn int_at(&self, name: &str, i: usize, v: u64) -> Result<()> {
        self.field(name).check_int(&format!("{}.{name}[{i}]", self.name), v)
    }

    /// Checks the `[lo, hi]` pair at key `name`, or at `name[i]` when `i` is given.
    pub(crate) fn pair(&self, name: &str, i: Option<usize>, r: [f64; 2]) -> Result<()> {
        let key = match i {
            Some(i) => format!("{}.{name}[{i}]", self.name),
            None => format!("{}.{name}", self.name),
        };
        let spec = self.field(name);
        for v in r {
            if !v.is_finite() {
                return Err(config_err(&key, Shown(v), "must be a finite number"));
            }
        }
        if r[0] > r[1] {
            let shown = format!("[{}, {}]", r[0], r[1]);
            return Err(config_err(&key, shown, "must be [lo, hi] with lo <= hi"));
        }
        r.iter().try_for_each(|&v| spec.check_f64(&key, v))
    }
}

/// A number as an error message shows it: plainly, or with an exponent where the plain
/// form would run to hundreds of digits (`1e308`, not a 309-digit integer).
pub(crate) struct Shown(pub(crate) f64);

impl std::fmt::Display for Shown {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let v = self.0;
        if v.is_finite() && v != 0.0 && !(1e-6..1e16).contains(&v.abs()) {
            write!(f, "{v:e}")
        } else {
            write!(f, "{v}")
        }
    }
}
