//! The `gputess` command line: thin argument handling over the library.

mod cli;
mod implicit_cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    quiet_headless_vulkan();
    let args = cli::Args::parse();
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("gputess: error: {e}");
            ExitCode::FAILURE
        }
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
