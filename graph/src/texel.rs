//! Decoding read-back texels (tests and tools compare GPU output with CPU math).

/// IEEE half -> f32.
pub fn f16_to_f32(h: u16) -> f32 {
    let sign = if h & 0x8000 != 0 { -1.0 } else { 1.0 };
    let exp = ((h >> 10) & 0x1f) as i32;
    let man = (h & 0x3ff) as f32;
    match exp {
        0 => sign * man * 2f32.powi(-24),
        31 if man == 0.0 => sign * f32::INFINITY,
        31 => f32::NAN,
        e => sign * (1.0 + man / 1024.0) * 2f32.powi(e - 15),
    }
}

/// f32 -> IEEE half, rounding to nearest (for test uploads; no subnormal outputs).
pub fn f32_to_f16(v: f32) -> u16 {
    let bits = v.to_bits();
    let sign = ((bits >> 16) & 0x8000) as u16;
    if v.is_nan() {
        return 0x7e00;
    }
    let a = v.abs();
    if a < 6.1e-5 {
        return sign;
    }
    if a >= 65520.0 {
        return sign | 0x7c00;
    }
    let exp = ((bits >> 23) & 0xff) as i32 - 127 + 15;
    let man = bits & 0x7f_ffff;
    let mut h = ((exp as u32) << 10) | (man >> 13);
    if man & 0x1000 != 0 {
        h += 1; // round half up; carries into the exponent correctly
    }
    sign | h as u16
}

/// Little-endian f16 texels -> f32.
pub fn decode_f16(bytes: &[u8]) -> Vec<f32> {
    bytes
        .chunks_exact(2)
        .map(|c| f16_to_f32(u16::from_le_bytes([c[0], c[1]])))
        .collect()
}

/// Little-endian f32 texels.
pub fn decode_f32(bytes: &[u8]) -> Vec<f32> {
    bytes
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

#[cfg(test)]
mod tests {
    #[test]
    fn halves() {
        assert_eq!(super::f16_to_f32(0x3c00), 1.0);
        assert_eq!(super::f16_to_f32(0xc000), -2.0);
        assert_eq!(super::f16_to_f32(0x3555), 0.333_251_95);
        assert_eq!(super::f16_to_f32(0x0001), 2f32.powi(-24));
        for v in [0.0f32, 1.0, -2.0, 0.5, 0.333, 17.25, 1000.0] {
            let back = super::f16_to_f32(super::f32_to_f16(v));
            assert!((back - v).abs() <= v.abs() * 1e-3, "{v} -> {back}");
        }
    }
}
