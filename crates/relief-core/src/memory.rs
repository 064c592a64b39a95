//! The memory cap every command checks its plan against before allocating, and how its
//! figures are printed. The estimates themselves live with what they estimate (the bake in
//! relief-bake, frames and relief textures in relief-render, the eval's plan in relief-eval).

/// The default cap on a command's estimated peak memory: 4 GiB.
pub const DEFAULT_MEMORY_CAP: u64 = 4 << 30;

/// Bytes as GiB or MiB with one decimal.
pub fn human_bytes(b: u64) -> String {
    let b = b as f64;
    if b >= (1u64 << 30) as f64 {
        format!("{:.1} GiB", b / (1u64 << 30) as f64)
    } else {
        format!("{:.1} MiB", b / (1u64 << 20) as f64)
    }
}

/// What a plan over the cap says: `"{what} needs about {needed}, over the memory cap of
/// {cap}"`; `None` when it fits.
pub fn over_cap(what: &str, needed: u64, cap: u64) -> Option<String> {
    (needed > cap).then(|| {
        format!(
            "{what} needs about {}, over the memory cap of {}",
            human_bytes(needed),
            human_bytes(cap)
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn figures_and_refusals() {
        assert_eq!(human_bytes(3 << 29), "1.5 GiB");
        assert_eq!(human_bytes(5 << 20), "5.0 MiB");
        assert_eq!(over_cap("x", 10, 10), None);
        assert_eq!(
            over_cap("x", 6 << 30, 4 << 30).unwrap(),
            "x needs about 6.0 GiB, over the memory cap of 4.0 GiB"
        );
    }
}
