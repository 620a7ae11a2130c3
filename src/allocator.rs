//! How long the allocator (mimalloc, the `mixlogic` binary's global allocator) keeps memory
//! that has been freed before it returns it to the operating system.
//!
//! mimalloc returns a free block to the system 10 ms after it is freed, by default. A batch
//! frees its written chunks (about a megabyte each) and, once the cache is full, an evicted
//! entry per new one, all the time: at 10 ms, the next chunk and the next entries get pages
//! that the system must fault in and zero again. On this service's 2-core machine that was
//! a fifth of a 10,000-point batch's time (README, benchmarks). A second keeps the pages
//! through any burst of work and still gives memory back within a second of quiet.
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

/// The environment variable from which mimalloc reads its purge delay when the process
/// starts. When it is set, its value stands.
pub const PURGE_DELAY_VARIABLE: &str = "MIMALLOC_PURGE_DELAY";

/// Sets mimalloc's purge delay to [`PURGE_DELAY_MS`], unless [`PURGE_DELAY_VARIABLE`] gives
/// one.
pub fn keep_freed_memory() {
    if std::env::var_os(PURGE_DELAY_VARIABLE).is_none() {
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

    /// Run in a child process started with the variable set (by
    /// `option_fifteen_is_the_purge_delay`): the option read is the one the variable sets.
    #[test]
    #[ignore = "run by option_fifteen_is_the_purge_delay in a child process"]
    fn child_reads_the_purge_delay_from_its_variable() {
        assert_eq!(std::env::var(PURGE_DELAY_VARIABLE).as_deref(), Ok("777"));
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
        let child = std::process::Command::new(std::env::current_exe().expect("test binary"))
            .args([
                "--exact",
                "allocator::tests::child_reads_the_purge_delay_from_its_variable",
                "--ignored",
                "--quiet",
            ])
            .env(PURGE_DELAY_VARIABLE, "777")
            .output()
            .expect("the test binary runs");
        let stdout = String::from_utf8_lossy(&child.stdout);
        assert!(child.status.success(), "{stdout}");
        assert!(
            stdout.contains("1 passed"),
            "the child ran no test: {stdout}"
        );
    }

    #[test]
    fn without_the_variable_the_delay_is_set() {
        // Test threads share the process: only this test sets the option here, and the
        // variable is not set in the test environment.
        if std::env::var_os(PURGE_DELAY_VARIABLE).is_some() {
            return;
        }
        keep_freed_memory();
        assert_eq!(purge_delay_ms(), PURGE_DELAY_MS);
    }
}
