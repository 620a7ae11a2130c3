//! How the allocator (mimalloc, the `mixlogic` binary's global allocator) deals with the
//! operating system's memory: how long it keeps memory that has been freed before it returns
//! it, and whether its memory comes in transparent huge pages.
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
//! Huge pages: mimalloc asks for transparent huge pages (2 MiB) on the memory it maps. A
//! service that caches results keeps taking memory it never had (a cold 10,000-point batch
//! about 90 MB), and on a virtual machine whose host takes back free memory a fresh huge page
//! costs the host's zeroing of all of it: there a cold batch's time doubled and varied by a
//! factor of two from one process to the next, where 4 KiB pages, which the guest mostly
//! finds among pages it has kept, gave steady times (README, Configuration). So the process
//! turns huge pages off, as mimalloc's own `MIMALLOC_ALLOW_THP=0` does, unless that variable
//! is set.
//!
//! This is the crate's one `unsafe` code: two calls into mimalloc's C API and two `prctl`
//! calls, which take and return plain integers.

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

/// The environment variable from which mimalloc reads whether it may use transparent huge
/// pages when the process starts (`0` turns them off; mimalloc's own default is on). When it
/// is set, the choice it gives stands.
pub const HUGE_PAGES_VARIABLE: &str = "MIMALLOC_ALLOW_THP";

/// Turns transparent huge pages off for the whole process (Linux's `PR_SET_THP_DISABLE`,
/// what mimalloc does for `MIMALLOC_ALLOW_THP=0`), unless [`HUGE_PAGES_VARIABLE`] is set.
/// The kernel then serves even the memory mimalloc mapped before with 4 KiB pages. Elsewhere
/// than on Linux, does nothing.
pub fn use_small_pages() {
    if std::env::var_os(HUGE_PAGES_VARIABLE).is_none() {
        set_huge_pages_disabled();
    }
}

/// Whether transparent huge pages are off for this process (always `false` elsewhere than
/// on Linux).
pub fn huge_pages_disabled() -> bool {
    #[cfg(target_os = "linux")]
    {
        #[expect(unsafe_code, reason = "a prctl call")]
        // SAFETY: PR_GET_THP_DISABLE reads a flag of the calling process; its other arguments
        // must be 0, and it takes no pointer.
        let flag = unsafe { libc::prctl(libc::PR_GET_THP_DISABLE, 0, 0, 0, 0) };
        flag == 1
    }
    #[cfg(not(target_os = "linux"))]
    false
}

fn set_huge_pages_disabled() {
    #[cfg(target_os = "linux")]
    {
        #[expect(unsafe_code, reason = "a prctl call")]
        // SAFETY: PR_SET_THP_DISABLE sets a flag of the calling process; its last three
        // arguments must be 0, and it takes no pointer. A kernel without it (before 3.15)
        // refuses it with EINVAL, which leaves the process as it was.
        let _ = unsafe { libc::prctl(libc::PR_SET_THP_DISABLE, 1, 0, 0, 0) };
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

    /// How a parent test tells its child process what to check, as `before,after`: the
    /// purge delay (ms) before and after `keep_freed_memory`, or whether huge pages are off
    /// before and after `use_small_pages`. Without it (as under `--include-ignored`), the
    /// child halves check nothing.
    const CHILD_EXPECTS: &str = "MIXLOGIC_ALLOCATOR_TEST_EXPECTS";

    /// Runs the ignored test `child` alone in a child process of this test binary, with the
    /// environment variables `unset` removed and then `set` set, and `expects` (`before,after`)
    /// in [`CHILD_EXPECTS`]; asserts that it ran and passed. The allocator's options and the
    /// kernel's flag are the process's: each case needs a process of its own.
    fn in_a_child_process(child: &str, unset: &[&str], set: Option<(&str, &str)>, expects: String) {
        let mut command = std::process::Command::new(std::env::current_exe().expect("test binary"));
        command.args(["--exact", child, "--ignored", "--quiet"]);
        command.env(CHILD_EXPECTS, expects);
        for variable in unset {
            command.env_remove(variable);
        }
        if let Some((variable, value)) = set {
            command.env(variable, value);
        }
        let output = command.output().expect("the test binary runs");
        let stdout = String::from_utf8_lossy(&output.stdout);
        assert!(output.status.success(), "{stdout}");
        assert!(
            stdout.contains("1 passed"),
            "the child ran no test: {stdout}"
        );
    }

    /// The `before,after` pair the parent asked the child to find, each read by `read`;
    /// `None` outside a child process.
    fn expected<T>(read: impl Fn(&str) -> T) -> Option<(T, T)> {
        let expects = std::env::var(CHILD_EXPECTS).ok()?;
        let (before, after) = expects.split_once(',').expect("before,after");
        Some((read(before), read(after)))
    }

    /// The purge delay in a child process: [`PURGE_DELAY_VARIABLES`] unset but for
    /// `variable` (a name and its value), found `before` and then `after`.
    fn delay_in_a_child_process(variable: Option<(&str, &str)>, before: c_long, after: c_long) {
        in_a_child_process(
            "allocator::tests::child_checks_the_delay",
            &PURGE_DELAY_VARIABLES,
            variable,
            format!("{before},{after}"),
        );
    }

    #[test]
    #[ignore = "run in child processes by the tests below"]
    fn child_checks_the_delay() {
        let Some((before, after)) = expected(|text| text.parse::<c_long>().expect("a delay in ms"))
        else {
            return;
        };
        assert_eq!(purge_delay_ms(), before, "the delay at start");
        keep_freed_memory();
        assert_eq!(purge_delay_ms(), after, "the delay once set");
    }

    /// The pages in a child process: [`HUGE_PAGES_VARIABLE`] set to `variable` (or unset),
    /// huge pages found off `before` and then `after`.
    fn pages_in_a_child_process(variable: Option<&str>, before: bool, after: bool) {
        in_a_child_process(
            "allocator::tests::child_checks_the_pages",
            &[HUGE_PAGES_VARIABLE],
            variable.map(|value| (HUGE_PAGES_VARIABLE, value)),
            format!("{before},{after}"),
        );
    }

    #[test]
    #[ignore = "run in child processes by the tests below"]
    fn child_checks_the_pages() {
        let Some((before, after)) = expected(|text| text.parse::<bool>().expect("a bool")) else {
            return;
        };
        assert_eq!(huge_pages_disabled(), before, "huge pages off at start");
        use_small_pages();
        assert_eq!(huge_pages_disabled(), after, "huge pages off once chosen");
    }

    #[test]
    #[cfg(target_os = "linux")]
    fn without_the_variable_huge_pages_are_turned_off() {
        pages_in_a_child_process(None, false, true);
    }

    #[test]
    #[cfg(target_os = "linux")]
    fn huge_pages_asked_for_stay_on() {
        pages_in_a_child_process(Some("1"), false, false);
    }

    #[test]
    #[cfg(target_os = "linux")]
    fn huge_pages_refused_by_the_variable_are_off_from_the_start() {
        // mimalloc itself turns them off when it starts.
        pages_in_a_child_process(Some("0"), true, true);
    }

    #[test]
    fn option_fifteen_is_the_purge_delay() {
        // mimalloc reads option 15 from the variable, and the delay it gives stands.
        delay_in_a_child_process(Some(("MIMALLOC_PURGE_DELAY", "777")), 777, 777);
    }

    #[test]
    fn a_delay_under_the_former_name_stands() {
        delay_in_a_child_process(Some(("MIMALLOC_RESET_DELAY", "555")), 555, 555);
    }

    #[test]
    fn without_the_variable_the_delay_is_set() {
        // From mimalloc's own default, 10 ms.
        delay_in_a_child_process(None, 10, PURGE_DELAY_MS);
    }
}
