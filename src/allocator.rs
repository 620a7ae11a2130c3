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

    /// Set in the child processes of these tests: the child halves check the allocator of a
    /// process started for them, and do nothing in any other (`--include-ignored`).
    const CHILD_MARKER: &str = "MIXLOGIC_ALLOCATOR_TEST_CHILD";

    fn in_a_child() -> bool {
        std::env::var_os(CHILD_MARKER).is_some()
    }

    /// Runs the ignored test `name` of this binary alone in a child process, with the purge
    /// delay variables unset but for `variable` (a name and its value), and asserts that it
    /// ran and passed. The allocator's options are the process's: each case needs a process
    /// of its own.
    fn in_a_child_process(name: &str, variable: Option<(&str, &str)>) {
        let mut child = std::process::Command::new(std::env::current_exe().expect("test binary"));
        child.args([
            "--exact",
            &format!("allocator::tests::{name}"),
            "--ignored",
            "--quiet",
        ]);
        child.env(CHILD_MARKER, "1");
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
    #[ignore = "run in a child process by option_fifteen_is_the_purge_delay"]
    fn child_reads_the_purge_delay_from_its_variable() {
        if !in_a_child() {
            return;
        }
        assert_eq!(purge_delay_ms(), 777);
        keep_freed_memory();
        assert_eq!(
            purge_delay_ms(),
            777,
            "a delay given by the variable stands"
        );
    }

    #[test]
    fn option_fifteen_is_the_purge_delay() {
        in_a_child_process(
            "child_reads_the_purge_delay_from_its_variable",
            Some(("MIMALLOC_PURGE_DELAY", "777")),
        );
    }

    #[test]
    #[ignore = "run in a child process by a_delay_under_the_former_name_stands"]
    fn child_keeps_the_delay_of_the_former_name() {
        if !in_a_child() {
            return;
        }
        keep_freed_memory();
        assert_eq!(purge_delay_ms(), 555);
    }

    #[test]
    fn a_delay_under_the_former_name_stands() {
        in_a_child_process(
            "child_keeps_the_delay_of_the_former_name",
            Some(("MIMALLOC_RESET_DELAY", "555")),
        );
    }

    #[test]
    #[ignore = "run in a child process by without_the_variable_the_delay_is_set"]
    fn child_sets_the_delay() {
        if !in_a_child() {
            return;
        }
        assert_ne!(
            purge_delay_ms(),
            PURGE_DELAY_MS,
            "mimalloc's own default differs"
        );
        keep_freed_memory();
        assert_eq!(purge_delay_ms(), PURGE_DELAY_MS);
    }

    #[test]
    fn without_the_variable_the_delay_is_set() {
        in_a_child_process("child_sets_the_delay", None);
    }
}
