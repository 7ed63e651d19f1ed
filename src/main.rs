//! The `gputess` command line: thin argument handling over the library.

mod cli;
mod eval_stream;
mod implicit_cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    use_transparent_huge_pages();
    quiet_headless_vulkan();
    eval_stream::handle_interrupts();
    let args = cli::Args::parse();
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let on_stdout = matches!(&e, gputess::Error::Io { path, .. } if path == "-");
            if on_stdout && standard_output_reader_gone() {
                return end_as_closed_pipe();
            }
            eprintln!("gputess: error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Whether standard output is a pipe (or socket) whose reader has gone.
///
/// A reader that stops early (`gputess eval in.json | head`) closes the
/// pipe under standard output, and the next write fails with "Broken
/// pipe": what the user asked for, not an error to report. The Rust
/// runtime ignores `SIGPIPE`, and the Vulkan driver may install its own
/// handler, so the write returns that error rather than ending the
/// process, and `main` asks here before reporting it.
fn standard_output_reader_gone() -> bool {
    #[cfg(target_os = "linux")]
    {
        let mut stdout = libc::pollfd {
            fd: libc::STDOUT_FILENO,
            events: 0,
            revents: 0,
        };
        // SAFETY: `poll` reads and writes the one `pollfd` it is given and
        // does not block with a zero timeout. Linux reports POLLERR on the
        // write end of a pipe whose readers are gone (POLLHUP for a
        // socket whose peer has gone).
        #[allow(unsafe_code)]
        let ready = unsafe { libc::poll(&mut stdout, 1, 0) };
        ready == 1 && stdout.revents & (libc::POLLERR | libc::POLLHUP) != 0
    }
    #[cfg(not(target_os = "linux"))]
    false
}

/// Ends the process as a closed pipe ends pipeline tools such as `cat`:
/// by `SIGPIPE`'s default action, silently (status 141 in the shell).
/// Outputs to files go through a temporary name and are renamed when
/// complete, so nothing is left half-written.
fn end_as_closed_pipe() -> ExitCode {
    #[cfg(target_os = "linux")]
    // SAFETY: restores SIGPIPE's default disposition and raises it in this
    // thread; no handler of ours is involved.
    #[allow(unsafe_code)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
        libc::raise(libc::SIGPIPE);
    }
    // Not reached where the signal ends the process: the shell's status
    // for a command ended by SIGPIPE.
    ExitCode::from(141)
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
