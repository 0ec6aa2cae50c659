//! The machine the figures were taken on, printed with every result: numbers without it cannot be compared.

use serde::Serialize;

/// A description of the machine.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Machine {
    /// CPU model name (`/proc/cpuinfo`), or `"unknown"`.
    pub cpu: String,
    /// Logical CPUs this process may use.
    pub logical_cpus: usize,
    /// Physical cores, when the system tells.
    pub physical_cores: Option<usize>,
    /// Total memory in bytes, when the system tells.
    pub memory_bytes: Option<u64>,
    /// Operating system and architecture.
    pub os: String,
    /// raylab's version.
    pub raylab_version: String,
}

impl Machine {
    /// Describes the machine this process runs on. Never fails: what cannot be read is left unknown.
    pub fn detect() -> Self {
        let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
        let meminfo = std::fs::read_to_string("/proc/meminfo").unwrap_or_default();
        Self {
            cpu: cpu_model(&cpuinfo).unwrap_or_else(|| "unknown".to_string()),
            logical_cpus: std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
            physical_cores: physical_cores(&cpuinfo),
            memory_bytes: mem_total(&meminfo),
            os: format!("{} {}", std::env::consts::OS, std::env::consts::ARCH),
            raylab_version: env!("CARGO_PKG_VERSION").to_string(),
        }
    }

    /// One line: `AMD EPYC, 2 logical CPUs (2 cores), 23.4 GiB, linux x86_64, raylab 0.1.0`.
    pub fn summary(&self) -> String {
        let cores = self.physical_cores.map(|c| format!(" ({c} cores)")).unwrap_or_default();
        let mem = self.memory_bytes.map(|b| format!(", {:.1} GiB", b as f64 / (1u64 << 30) as f64)).unwrap_or_default();
        format!(
            "{}, {} logical CPUs{cores}{mem}, {}, raylab {}",
            self.cpu, self.logical_cpus, self.os, self.raylab_version
        )
    }
}

/// `model name` (x86) or `Model`/`Hardware` (ARM) of the first processor.
fn cpu_model(cpuinfo: &str) -> Option<String> {
    ["model name", "Model", "Hardware", "cpu model"].iter().find_map(|key| {
        cpuinfo.lines().find_map(|l| {
            let (k, v) = l.split_once(':')?;
            (k.trim() == *key && !v.trim().is_empty()).then(|| v.trim().to_string())
        })
    })
}

/// Distinct (physical id, core id) pairs.
fn physical_cores(cpuinfo: &str) -> Option<usize> {
    let mut pairs = std::collections::BTreeSet::new();
    let (mut phys, mut core) = (None, None);
    for l in cpuinfo.lines().chain(std::iter::once("")) {
        if l.trim().is_empty() {
            if let Some(c) = core.take() {
                pairs.insert((phys.take().unwrap_or(0), c));
            }
            continue;
        }
        if let Some((k, v)) = l.split_once(':') {
            match k.trim() {
                "physical id" => phys = v.trim().parse::<u32>().ok(),
                "core id" => core = v.trim().parse::<u32>().ok(),
                _ => {}
            }
        }
    }
    (!pairs.is_empty()).then_some(pairs.len())
}

/// `MemTotal` in bytes.
fn mem_total(meminfo: &str) -> Option<u64> {
    let line = meminfo.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_proc_files() {
        let cpuinfo = "processor\t: 0\nmodel name\t: AMD EPYC 7B13\nphysical id\t: 0\ncore id\t: 0\n\n\
                       processor\t: 1\nmodel name\t: AMD EPYC 7B13\nphysical id\t: 0\ncore id\t: 1\n\n\
                       processor\t: 2\nmodel name\t: AMD EPYC 7B13\nphysical id\t: 0\ncore id\t: 1\n";
        assert_eq!(cpu_model(cpuinfo).as_deref(), Some("AMD EPYC 7B13"));
        assert_eq!(physical_cores(cpuinfo), Some(2));
        assert_eq!(mem_total("MemTotal:       24576000 kB\nMemFree: 1 kB\n"), Some(24_576_000 * 1024));
        assert_eq!(cpu_model(""), None);
        assert!(Machine::detect().logical_cpus >= 1);
    }
}
