//! `thermo.csv`: one row per `output.thermo_every` steps (and the last step).

use crate::error::{Error, Result};
use crate::sim::Thermo;
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};

pub const HEADER: &str = "step,time,temperature,pressure,kinetic_energy,potential_energy,virial_conservative,virial_dissipative,virial_random";

pub struct ThermoWriter {
    path: PathBuf,
    out: std::io::BufWriter<std::fs::File>,
}

impl ThermoWriter {
    /// Creates the file, or, on a restart from step `keep_upto`, keeps the rows
    /// up to that step and appends after them.
    pub fn open(path: &Path, keep_upto: Option<u64>) -> Result<Self> {
        let mut kept = Vec::new();
        if let (Some(limit), Ok(f)) = (keep_upto, std::fs::File::open(path)) {
            for line in std::io::BufReader::new(f).lines().map_while(|l| l.ok()).skip(1) {
                match line.split(',').next().and_then(|s| s.parse::<u64>().ok()) {
                    Some(s) if s <= limit => kept.push(line),
                    _ => {}
                }
            }
        }
        let f = std::fs::File::create(path).map_err(|e| Error::io(path, e))?;
        let mut out = std::io::BufWriter::new(f);
        let io = |e| Error::io(path, e);
        writeln!(out, "{HEADER}").map_err(io)?;
        for l in kept {
            writeln!(out, "{l}").map_err(io)?;
        }
        out.flush().map_err(io)?;
        Ok(ThermoWriter { path: path.to_path_buf(), out })
    }

    pub fn write(&mut self, t: &Thermo) -> Result<()> {
        let p = self.path.clone();
        writeln!(
            self.out,
            "{},{},{},{},{},{},{},{},{}",
            t.step,
            t.time,
            t.temperature,
            t.pressure,
            t.kinetic_energy,
            t.potential_energy,
            t.virial[0],
            t.virial[1],
            t.virial[2]
        )
        .and_then(|_| self.out.flush())
        .map_err(|e| Error::io(p, e))
    }

    pub fn flush(&mut self) -> Result<()> {
        let p = self.path.clone();
        self.out.flush().map_err(|e| Error::io(p, e))
    }
}
