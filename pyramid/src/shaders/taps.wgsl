// The [1 3 3 1]/8 taps of a reduced axis, shared by level0.wgsl and downsample.wgsl
// (prepended to each).
//
// Destination texel j of a reduced axis (source size n, destination size m) has its
// centre at (j + 0.5) n / m source texels, so that every level spans the same texture
// space. For an even n (m = n / 2) that is the edge between source texels 2j and
// 2j + 1 and the taps land on texels 2j - 1 .. 2j + 2. For an odd n the centre falls
// inside a texel: each tap is then the linear blend of two neighbouring texels, as a
// filtering sampler would read it, and the four taps read five texels.

const W4 = array<f32, 4>(0.125, 0.375, 0.375, 0.125);

// First source texel and blend fraction of destination texel `j` on an axis
// reduced from `n` to `m` texels.
fn first_tap(j: u32, n: i32, m: u32) -> vec2<f32> {
    let c = (f32(j) + 0.5) * f32(n) / f32(m);
    let q = c - 2.0;
    let i0 = floor(q);
    return vec2<f32>(i0, q - i0);
}

// Weight of the t-th of the five texels read: the blend of kernel taps t - 1 and t.
fn tap_weight(t: i32, f: f32) -> f32 {
    var w = 0.0;
    if (t < 4) {
        w += W4[t] * (1.0 - f);
    }
    if (t > 0) {
        w += W4[t - 1] * f;
    }
    return w;
}

