//! A temporary folder shared with a peer renderer or library run in Python: the inputs a bench
//! writes, the answers the peer writes back, the numbers it prints. Included by the model bench
//! (`support/peers.rs`) and the simulator's (`crates/sim/benches/sim.rs`); the scripts are found
//! in the including crate's `benches/peers/`.

use std::path::{Path, PathBuf};

/// A temporary folder of inputs and answers shared with a peer, removed when dropped.
pub struct Exchange(PathBuf);

impl Exchange {
    /// A new folder under the system's temporary one, named after `what` and this process.
    pub fn new(what: &str) -> Result<Exchange, String> {
        let dir = std::env::temp_dir().join(format!("sslf-{what}-peer-{}", std::process::id()));
        std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        Ok(Exchange(dir))
    }

    /// The folder itself.
    pub fn dir(&self) -> &Path {
        &self.0
    }

    /// Where `name` lies in the folder.
    pub fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }

    /// Writes `v` as little-endian words (unused by the simulator bench, which writes JSON).
    #[allow(dead_code)]
    pub fn write<T: Copy, const N: usize>(
        &self,
        name: &str,
        v: &[[T; N]],
        bytes: fn(T) -> [u8; 4],
    ) -> Result<(), String> {
        let raw: Vec<u8> = v.iter().flatten().flat_map(|x| bytes(*x)).collect();
        std::fs::write(self.path(name), raw).map_err(|e| format!("{name}: {e}"))
    }

    /// The bytes of `name`.
    pub fn read(&self, name: &str) -> Result<Vec<u8>, String> {
        std::fs::read(self.path(name)).map_err(|e| format!("{name}: {e}"))
    }

    /// Runs `benches/peers/<script>` with `args`; the numbers it prints.
    pub fn run(&self, script: &str, args: &[String], install: &str) -> Result<Vec<f64>, String> {
        let python = std::env::var("SSLF_PYTHON").unwrap_or_else(|_| "python3".into());
        let script = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("benches/peers")
            .join(script);
        let run = std::process::Command::new(&python)
            .arg(&script)
            .args(args)
            .output()
            .map_err(|e| format!("{python}: {e}"))?;
        if !run.status.success() {
            let err = String::from_utf8_lossy(&run.stderr);
            return Err(format!(
                "{python} failed: {} ({install}, or set SSLF_PYTHON)",
                err.lines().last().unwrap_or("")
            ));
        }
        let text = String::from_utf8_lossy(&run.stdout);
        text.split_whitespace()
            .map(|w| {
                w.parse::<f64>()
                    .map_err(|_| format!("unexpected output {text:?}"))
            })
            .collect()
    }
}

impl Drop for Exchange {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}
