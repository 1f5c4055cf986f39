//! The `pedplan` binary run as a user runs it: arguments, environment and
//! standard input in; exit code, standard output and standard error out.

use std::ffi::OsStr;
use std::io::Write;
use std::process::{Command, Stdio};

/// The `pedplan` binary of this build, as a [`Cli`] to add arguments to.
///
/// A macro because only the test being compiled knows where the binary is:
/// cargo sets `CARGO_BIN_EXE_pedplan` when it compiles an integration test,
/// not when it compiles this library.
#[macro_export]
macro_rules! cli {
    () => {
        $crate::cli::Cli::new(env!("CARGO_BIN_EXE_pedplan"))
    };
}

/// One run of `pedplan` to be made: its command line, environment and standard input.
pub struct Cli {
    command: Command,
    stdin: Vec<u8>,
}

/// How a run of `pedplan` ended and what it printed.
#[derive(Debug)]
pub struct Run {
    /// The exit code; -1 when a signal ended the process.
    pub code: i32,
    /// Standard output (UTF-8).
    pub stdout: String,
    /// Standard error (UTF-8).
    pub stderr: String,
}

impl Cli {
    /// The binary at `bin` with no arguments and an empty standard input
    /// (the [`cli!`](crate::cli!) macro passes this build's `pedplan`).
    pub fn new(bin: impl AsRef<OsStr>) -> Self {
        Cli {
            command: Command::new(bin),
            stdin: Vec::new(),
        }
    }

    /// Adds one argument.
    pub fn arg(mut self, arg: impl AsRef<OsStr>) -> Self {
        self.command.arg(arg);
        self
    }

    /// Adds arguments.
    pub fn args(mut self, args: impl IntoIterator<Item = impl AsRef<OsStr>>) -> Self {
        self.command.args(args);
        self
    }

    /// Sets an environment variable of the run.
    pub fn env(mut self, key: impl AsRef<OsStr>, value: impl AsRef<OsStr>) -> Self {
        self.command.env(key, value);
        self
    }

    /// What the run reads on standard input.
    pub fn stdin(mut self, text: impl AsRef<[u8]>) -> Self {
        self.stdin = text.as_ref().to_vec();
        self
    }

    /// Runs it to the end: writes the standard input, closes it, and collects
    /// the exit code and both outputs.
    pub fn run(mut self) -> Run {
        let mut child = self
            .command
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("pedplan runs");
        child
            .stdin
            .take()
            .expect("a piped stdin")
            .write_all(&self.stdin)
            .expect("pedplan reads its stdin");
        let out = child.wait_with_output().expect("pedplan ends");
        Run {
            code: out.status.code().unwrap_or(-1),
            stdout: String::from_utf8(out.stdout).expect("pedplan prints UTF-8"),
            stderr: String::from_utf8(out.stderr).expect("pedplan prints UTF-8"),
        }
    }

    /// The command itself, for a run that the caller drives (a server that
    /// keeps running, read while it runs). The standard input set here is not used.
    pub fn command(self) -> Command {
        self.command
    }
}

impl Run {
    /// Whether `pedplan` exited with code 0.
    pub fn success(&self) -> bool {
        self.code == 0
    }
}
