//! Python arguments checked before any work: integers of any Python size, thread counts and
//! the size of the arrays copied out of numpy.
//!
//! A Python int that does not fit the Rust type, a float where an integer is due, or an
//! array too large to copy would otherwise be an `OverflowError`, a `TypeError` or an abort
//! (Rust cannot recover from a failed allocation); each is one of the package's errors here.

use pyo3::prelude::*;
use pyo3::types::PyBool;

/// At most this many bytes of input values are copied out of numpy per call (2 GiB: 2**30
/// uint16 genes, 2**28 float64 parameters, i.e. 2.8 million genomes of 381 genes, weeks of
/// evaluation on one machine), and at most as many bytes of output are built. Larger
/// requests are refused before anything is allocated.
pub const MAX_COPY_BYTES: usize = 1 << 31;

/// The largest thread count of an evaluator's pool: 4 per CPU of this machine, and never
/// more than 1024 (more threads than that only cost time: 10,000 threads took 110 s for a
/// 0.46 s measurement on 2 CPUs).
pub fn max_threads() -> usize {
    let cpus = std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get);
    cpus.saturating_mul(4).min(1024)
}

/// The number of CPUs that [`max_threads`] counts.
pub fn cpus() -> usize {
    std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
}

/// The thread counts an evaluator takes, as errors say them: `an integer in [1, 8] (at most 4
/// per CPU, 2 here, and 1024)`.
pub fn threads_rule() -> String {
    format!("an integer in [1, {}] (at most 4 per CPU, {} here, and 1024)", max_threads(), cpus())
}

/// The largest thread count of an evaluator here and the rule as errors say it: what a
/// command line checks `--threads` against before any work.
#[pyfunction]
pub fn thread_limit() -> (usize, String) {
    (max_threads(), threads_rule())
}

/// `obj` as an integer in `[lo, hi]`; otherwise `make_err` of a one-line message naming
/// `name`, the value and `allowed`. Accepts Python ints of any size and numpy integers;
/// refuses bools, floats and other types (by name).
pub fn int_in(
    obj: &Bound<'_, PyAny>,
    name: &str,
    (lo, hi): (i64, i64),
    allowed: &str,
    make_err: fn(String) -> PyErr,
) -> PyResult<i64> {
    let shown = obj.repr().map_or_else(|_| "?".to_owned(), |r| r.to_string());
    if obj.is_instance_of::<PyBool>() {
        return Err(make_err(format!("{name} = {}: {allowed}", value_and_kind(obj))));
    }
    match obj.extract::<i64>() {
        Ok(v) if (lo..=hi).contains(&v) => Ok(v),
        Ok(_) => Err(make_err(format!("{name} = {shown}: {allowed}"))),
        // An integer that does not fit i64 still has __index__.
        Err(_) if obj.call_method0("__index__").is_ok() => {
            Err(make_err(format!("{name} = {shown}: {allowed}")))
        }
        Err(_) => Err(make_err(format!("{name} = {}: {allowed}", value_and_kind(obj)))),
    }
}

/// `Err(message)` if `count` values of `item_bytes` each (`None`: the count overflowed)
/// exceed [`MAX_COPY_BYTES`]; `what` says what they are, e.g. `a population of shape
/// (1000000000, 381)`.
pub fn check_size(count: Option<usize>, item_bytes: usize, what: &str) -> Result<(), String> {
    let bytes = count.and_then(|n| n.checked_mul(item_bytes));
    match bytes {
        Some(b) if b <= MAX_COPY_BYTES => Ok(()),
        _ => {
            let size = match (count, bytes) {
                (Some(n), Some(b)) => {
                    format!("{n} values, {:.1} GiB", b as f64 / f64::from(1u32 << 30))
                }
                (Some(n), None) => format!("{n} values"),
                _ => "more values than memory can address".to_owned(),
            };
            Err(format!(
                "{what} holds {size}; at most {MAX_COPY_BYTES} bytes (2 GiB) are copied or built per call: \
                 split it into smaller calls"
            ))
        }
    }
}

/// The type of `obj` as an error message says it, with its article: "an int", "a str";
/// "None" for None.
pub fn a_kind(obj: &Bound<'_, PyAny>) -> String {
    if obj.is_none() {
        return "None".to_owned();
    }
    with_article(&obj.get_type().name().map_or_else(|_| "?".into(), |n| n.to_string()))
}

/// A refused value as an error message shows it: its repr and its type, "2.0 (a float)";
/// "None" alone.
pub fn value_and_kind(obj: &Bound<'_, PyAny>) -> String {
    let shown = obj.repr().map_or_else(|_| "?".to_owned(), |r| r.to_string());
    if obj.is_none() {
        shown
    } else {
        format!("{shown} ({})", a_kind(obj))
    }
}

/// `name` after its article, "an" before a, e, i or o and before "ndarray" (said
/// "en-dee-array"): "an int", "a float", "a uint16", "an ndarray".
pub fn with_article(name: &str) -> String {
    let an = name.chars().next().is_some_and(|c| "aeioAEIO".contains(c)) || name == "ndarray";
    format!("{} {name}", if an { "an" } else { "a" })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_beyond_the_copy_limit_are_refused_with_their_size() {
        assert!(check_size(Some(381 * 100), 2, "x").is_ok());
        assert!(check_size(Some(MAX_COPY_BYTES / 2), 2, "x").is_ok());
        let err = check_size(Some(381_000_000_000), 2, "a population").unwrap_err();
        assert!(err.contains("a population holds 381000000000 values, 709.7 GiB"), "{err}");
        assert!(check_size(Some(usize::MAX), 2, "x").unwrap_err().contains("values"));
        assert!(check_size(None, 8, "x").unwrap_err().contains("than memory can address"));
    }

    #[test]
    fn a_type_name_takes_the_article_its_first_letter_sounds() {
        let said: Vec<String> =
            ["int", "float", "str", "object", "Element", "uint16", "list", "ndarray"]
                .map(with_article)
                .into();
        assert_eq!(
            said,
            [
                "an int",
                "a float",
                "a str",
                "an object",
                "an Element",
                "a uint16",
                "a list",
                "an ndarray"
            ]
        );
    }

    #[test]
    fn threads_are_bounded_by_the_machine_and_1024() {
        assert!(max_threads() >= 4 && max_threads() <= 1024);
        assert_eq!(max_threads(), (4 * cpus()).min(1024));
    }
}
