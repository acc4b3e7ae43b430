//! What machine a figure or a run came from: the CPU model, printed beside every timing and
//! recorded in each run directory (`machine.txt`), because the machines of this project differ
//! and burn's (and the fused engine's) results depend on the CPU's kernels and caches.

/// The CPU's model name (Linux: `/proc/cpuinfo`), or "unknown".
pub fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into())
}

/// The caches as `lscpu` names them (`L1d 64 KiB, L2 1 MiB, ...`), when sysfs tells; blocking
/// of the matrix kernels is chosen from them.
pub fn caches() -> String {
    let dir = std::path::Path::new("/sys/devices/system/cpu/cpu0/cache");
    let mut out = Vec::new();
    for i in 0..8 {
        let read =
            |f: &str| std::fs::read_to_string(dir.join(format!("index{i}/{f}"))).ok().map(|s| s.trim().to_string());
        let (Some(level), Some(kind), Some(size)) = (read("level"), read("type"), read("size")) else { continue };
        let kind = match kind.as_str() {
            "Data" => "d",
            "Instruction" => "i",
            _ => "",
        };
        out.push(format!("L{level}{kind} {size}"));
    }
    if out.is_empty() { "unknown".into() } else { out.join(", ") }
}
