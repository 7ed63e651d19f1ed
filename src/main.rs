//! The `gputess` command line: thin argument handling over the library.

mod cli;
mod eval_stream;
mod implicit_cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    use_transparent_huge_pages();
    stop_quietly_on_closed_pipes();
    quiet_headless_vulkan();
    eval_stream::handle_interrupts();
    let args = cli::Args::parse();
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("gputess: error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// A reader that stops early (`gputess eval in.json | head`) closes the
/// pipe under the output. The Rust runtime ignores `SIGPIPE`, so the next
/// write fails: `println!` panics and a streamed write ends in an error
/// message, for what the user asked for. With the signal's default action
/// restored the process ends silently there, as `cat` and the other
/// pipeline tools do (the shell reports status 141). Files are written to a
/// temporary name and renamed when complete, and a pipe carries nothing
/// that needs cleaning up, so nothing is left half-done.
fn stop_quietly_on_closed_pipes() {
    #[cfg(target_os = "linux")]
    // SAFETY: called in `main` before any other thread exists; SIG_DFL is
    // a valid disposition for SIGPIPE.
    #[allow(unsafe_code)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// Mesa's Vulkan drivers bring up Wayland support when the instance is
/// created, and libwayland prints `error: XDG_RUNTIME_DIR is invalid or not
/// set in the environment.` when that variable is missing, as it is on
/// headless machines: noise for a tool that never opens a window. With the
/// variable naming a private directory (mode 0700, ours, as the XDG base
/// directory specification asks) libwayland finds no compositor there and
/// stays silent. This runs first thing in `main`, before any thread exists,
/// so that changing the environment is sound.
fn quiet_headless_vulkan() {
    #[cfg(unix)]
    {
        use std::os::unix::fs::{DirBuilderExt, MetadataExt, PermissionsExt};
        // libwayland wants an absolute path; anything else counts as unset.
        let current = std::env::var_os("XDG_RUNTIME_DIR");
        if current.is_some_and(|d| std::path::Path::new(&d).is_absolute()) {
            return;
        }
        let Ok(uid) = std::fs::metadata("/proc/self").map(|m| m.uid()) else {
            return;
        };
        for base in [std::env::temp_dir(), "/tmp".into()] {
            let dir = base.join(format!("gputess-runtime-{uid}"));
            // An existing directory is used only if it is ours and private.
            let _ = std::fs::DirBuilder::new().mode(0o700).create(&dir);
            let private = std::fs::symlink_metadata(&dir)
                .is_ok_and(|m| m.is_dir() && m.uid() == uid && m.permissions().mode() & 0o077 == 0);
            if private && dir.is_absolute() {
                std::env::set_var("XDG_RUNTIME_DIR", &dir);
                return;
            }
        }
    }
}

/// The environment variable through which glibc's allocator is asked to
/// back large allocations with transparent huge pages.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
const GLIBC_TUNABLES: &str = "GLIBC_TUNABLES";

/// Restarts the process with glibc's `glibc.malloc.hugetlb=1` tunable
/// when the kernel offers transparent huge pages only on request
/// (`madvise` mode, the common default) and the tunable is not set yet.
///
/// Why: the outputs of bulk evaluation are hundreds of megabytes that are
/// written once, and with 4 KiB pages the page faults cost more than the
/// evaluation itself (on the 2-core reference machine, 1M cubics x 64
/// samples: 270 ms of faults for 55 ms of work). With the tunable, glibc
/// asks for 2 MiB pages on its large allocations, which cuts the faults by
/// about 500x. Tunables are read only at process start, hence the
/// restart; it happens once (the restarted process sees the tunable) and
/// is skipped wherever it cannot help or fails.
fn use_transparent_huge_pages() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        use std::os::unix::process::CommandExt;
        let current = std::env::var(GLIBC_TUNABLES).unwrap_or_default();
        if current.contains("glibc.malloc.hugetlb") {
            return;
        }
        let on_request = std::fs::read_to_string("/sys/kernel/mm/transparent_hugepage/enabled")
            .is_ok_and(|mode| mode.contains("[madvise]"));
        let Ok(exe) = std::env::current_exe() else {
            return;
        };
        if !on_request {
            return;
        }
        let tunables = if current.is_empty() {
            "glibc.malloc.hugetlb=1".to_string()
        } else {
            format!("{current}:glibc.malloc.hugetlb=1")
        };
        let mut args = std::env::args_os();
        let program = args.next();
        let mut command = std::process::Command::new(exe);
        if let Some(program) = program {
            command.arg0(program);
        }
        // `exec` only returns on failure; then this process just goes on.
        let _ = command.args(args).env(GLIBC_TUNABLES, tunables).exec();
    }
}
