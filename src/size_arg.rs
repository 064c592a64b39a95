//! The `WxH` size argument of `relief render`, `relief view` and `relief eval` (`--size`):
//! one parser, one set of messages.

/// `WxH` (or `WXH`) with both sides positive integers.
pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("expected WxH with positive integers, got `{s}`");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let (w, h): (u32, u32) = (w.trim().parse().map_err(|_| bad())?, h.trim().parse().map_err(|_| bad())?);
    if w == 0 || h == 0 {
        return Err(format!("size `{s}`: both sides must be at least 1 pixel"));
    }
    Ok((w, h))
}
