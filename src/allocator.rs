//! How long the allocator (mimalloc, the `mixlogic` binary's global allocator) keeps memory
//! that has been freed before it returns it to the operating system.
//!
//! mimalloc returns a free block to the system 10 ms after it is freed, by default. A batch
//! frees its written chunks (about a megabyte each) and, once the cache is full, an evicted
//! entry per new one, all the time: at 10 ms, the next chunk and the next entries get pages
//! that the system must fault in and zero again. On this service's 2-core machine that was
//! about a tenth of a 10,000-point batch's time (README, benchmarks). A second keeps the pages
//! through any burst of work.
//!
//! What the delay does not do: mimalloc v2 has no purging thread. It purges what has waited
//! long enough during its own later calls, so an idle process keeps the memory it held until
//! it allocates or frees again. A whole segment handed back to mimalloc's arena waits the
//! delay times `arena_purge_mult` (10, left as it is): 10 s.
//!
//! This is the crate's one `unsafe` code: two calls into mimalloc's C API, which take and
//! return plain integers.

use std::ffi::c_long;

/// The number of mimalloc's `mi_option_purge_delay` (`mimalloc.h`), which its Rust bindings
/// do not name. The order of that enumeration is part of mimalloc's ABI: retired options
/// keep their places as placeholders, in v2 as in v3.
const PURGE_DELAY_OPTION: libmimalloc_sys::mi_option_t = 15;

/// How long a freed block stays with the process before mimalloc returns it, ms.
pub const PURGE_DELAY_MS: c_long = 1000;

/// The environment variables from which mimalloc reads its purge delay when the process
/// starts: its name and the one it had before (`reset_delay`), which mimalloc still reads.
/// When either is set, the delay it gives stands.
pub const PURGE_DELAY_VARIABLES: [&str; 2] = ["MIMALLOC_PURGE_DELAY", "MIMALLOC_RESET_DELAY"];

/// Sets mimalloc's purge delay to [`PURGE_DELAY_MS`], unless one of
/// [`PURGE_DELAY_VARIABLES`] gives one.
pub fn keep_freed_memory() {
    if PURGE_DELAY_VARIABLES
        .iter()
        .all(|variable| std::env::var_os(variable).is_none())
    {
        set_purge_delay_ms(PURGE_DELAY_MS);
    }
}

/// mimalloc's purge delay now, ms (−1: never purge).
pub fn purge_delay_ms() -> c_long {
    #[expect(unsafe_code, reason = "a call into mimalloc's C API")]
    // SAFETY: `mi_option_get` reads an entry of mimalloc's option table by its number, which
    // is in range; it takes no pointer.
    unsafe {
        libmimalloc_sys::mi_option_get(PURGE_DELAY_OPTION)
    }
}

fn set_purge_delay_ms(delay: c_long) {
    #[expect(unsafe_code, reason = "a call into mimalloc's C API")]
    // SAFETY: `mi_option_set` writes an entry of mimalloc's option table by its number, which
    // is in range; it takes no pointer, and mimalloc reads the entry atomically.
    unsafe {
        libmimalloc_sys::mi_option_set(PURGE_DELAY_OPTION, delay);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// How a parent test tells its child process what to check: the purge delay before and
    /// after `keep_freed_memory`, ms, as `before,after`. Without it (as under
    /// `--include-ignored`), the child half checks nothing.
    const CHILD_EXPECTS: &str = "MIXLOGIC_ALLOCATOR_TEST_EXPECTS";

    /// Runs `child_checks_the_delay` alone in a child process of this test binary, with the
    /// purge delay variables unset but for `variable` (a name and its value), and asserts
    /// that it ran and found the delay `before` and then `after`. The allocator's options
    /// are the process's: each case needs a process of its own.
    fn in_a_child_process(variable: Option<(&str, &str)>, before: c_long, after: c_long) {
        let mut child = std::process::Command::new(std::env::current_exe().expect("test binary"));
        child.args([
            "--exact",
            "allocator::tests::child_checks_the_delay",
            "--ignored",
            "--quiet",
        ]);
        child.env(CHILD_EXPECTS, format!("{before},{after}"));
        for unset in PURGE_DELAY_VARIABLES {
            child.env_remove(unset);
        }
        if let Some((variable, value)) = variable {
            child.env(variable, value);
        }
        let child = child.output().expect("the test binary runs");
        let stdout = String::from_utf8_lossy(&child.stdout);
        assert!(child.status.success(), "{stdout}");
        assert!(
            stdout.contains("1 passed"),
            "the child ran no test: {stdout}"
        );
    }

    #[test]
    #[ignore = "run in child processes by the tests below"]
    fn child_checks_the_delay() {
        let Ok(expects) = std::env::var(CHILD_EXPECTS) else {
            return;
        };
        let (before, after) = expects.split_once(',').expect("before,after");
        let ms = |text: &str| text.parse::<c_long>().expect("a delay in ms");
        assert_eq!(purge_delay_ms(), ms(before), "the delay at start");
        keep_freed_memory();
        assert_eq!(purge_delay_ms(), ms(after), "the delay once set");
    }

    #[test]
    fn option_fifteen_is_the_purge_delay() {
        // mimalloc reads option 15 from the variable, and the delay it gives stands.
        in_a_child_process(Some(("MIMALLOC_PURGE_DELAY", "777")), 777, 777);
    }

    #[test]
    fn a_delay_under_the_former_name_stands() {
        in_a_child_process(Some(("MIMALLOC_RESET_DELAY", "555")), 555, 555);
    }

    #[test]
    fn without_the_variable_the_delay_is_set() {
        // From mimalloc's own default, 10 ms.
        in_a_child_process(None, 10, PURGE_DELAY_MS);
    }
}
