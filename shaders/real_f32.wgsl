// The f32 kernels' float and its functions (joined before common.wgsl; real_f64.wgsl is the
// f64 kernels'). The built-in sin, cos and inverseSqrt are the driver's; atan is our own, to
// ~1 ulp (Cephes atanf), since lavapipe's is only ~3.5e-6.

alias real = f32;

// Both at once, as the f64 kernels compute them.
fn sin_cos_real(x: real) -> vec2<real> {
    return vec2<real>(sin(x), cos(x));
}

fn inverse_sqrt_real(x: real) -> real {
    return inverseSqrt(x);
}

// Cephes atanf: range reduction by tan(pi/8), tan(3pi/8).
fn atan_real(x: real) -> real {
    let a = abs(x);
    var y = real(0.0);
    var z = a;
    if (a > 2.414213562373095) {
        y = 1.5707963267948966;
        z = -1.0 / a;
    } else if (a > 0.4142135623730950) {
        y = 0.7853981633974483;
        z = (a - 1.0) / (a + 1.0);
    }
    let zz = z * z;
    let p = (((8.05374449538e-2 * zz - 1.38776856032e-1) * zz + 1.99777106478e-1) * zz
        - 3.33329491539e-1) * zz * z + z;
    return sign(x) * (y + p);
}
