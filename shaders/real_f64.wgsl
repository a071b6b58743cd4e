// The f64 kernels' float and its functions (joined before common.wgsl; real_f32.wgsl is the
// f32 kernels'). SPIR-V's GLSL.std.450 defines sin, cos and atan only for 16- and 32-bit
// floats (wgpu issue 6087: f64 sin returns garbage on some drivers), so they are written here
// for f64 after Cephes (sin.c, atan.c), each to a few ulps; sqrt and floor are exact in f64.
// src/gpu/accuracy.rs (tests) holds them to the CPU's on many arguments.

alias real = f64;

// pi/4 in three parts (Cephes DP1..DP3) for the reduction x - j pi/4, exact for |x| < 1e8.
const PIO4_1: f64 = 7.85398125648498535156e-1;
const PIO4_2: f64 = 3.77489470793079817668e-8;
const PIO4_3: f64 = 2.69515142907905952645e-15;

// sin and cos of x: reduced to z in [-pi/4, pi/4] and the octant j, then the minimax
// polynomials of Cephes' sin.c on z^2.
fn sin_cos_real(x: real) -> vec2<real> {
    let a = abs(x);
    var j = floor(a * 1.27323954473516268615); // 4 / pi
    j = j + (j % 2.0); // even octant: z in [-pi/4, pi/4]
    let z = ((a - j * PIO4_1) - j * PIO4_2) - j * PIO4_3;
    let zz = z * z;
    let s = z + z * zz * (((((1.58962301576546568060e-10 * zz - 2.50507477628578072866e-8) * zz
        + 2.75573136213857245213e-6) * zz - 1.98412698295895385996e-4) * zz
        + 8.33333333332211858878e-3) * zz - 1.66666666666666307295e-1);
    let c = 1.0 - 0.5 * zz + zz * zz * (((((-1.13585365213876817300e-11 * zz
        + 2.08757008419747316778e-9) * zz - 2.75573141792967388112e-7) * zz
        + 2.48015872888517045348e-5) * zz - 1.38888888888730564116e-3) * zz
        + 4.16666666666665929218e-2);
    // j / 2 mod 4 picks the quadrant: (sin, cos) of z rotated by a multiple of pi/2.
    let q = u32(j * 0.5 - 4.0 * floor(j * 0.125));
    var sc = vec2<real>(s, c);
    if (q == 1u) {
        sc = vec2<real>(c, -s);
    } else if (q == 2u) {
        sc = vec2<real>(-s, -c);
    } else if (q == 3u) {
        sc = vec2<real>(-c, s);
    }
    // sin is odd, cos even.
    return vec2<real>(select(sc.x, -sc.x, x < 0.0), sc.y);
}

fn inverse_sqrt_real(x: real) -> real {
    return 1.0 / sqrt(x);
}

// Cephes atan: x reduced by tan(3 pi/8) and 0.66, then a rational function of x^2; the
// MOREBITS terms restore pi/2 and pi/4 beyond f64's rounding of them.
fn atan_real(x: real) -> real {
    let a = abs(x);
    var y = real(0.0);
    var z = a;
    var more = real(0.0);
    if (a > 2.41421356237309504880) {
        y = 1.57079632679489661923;
        z = -1.0 / a;
        more = 6.123233995736765886130e-17;
    } else if (a > 0.66) {
        y = 0.78539816339744830962;
        z = (a - 1.0) / (a + 1.0);
        more = 0.5 * 6.123233995736765886130e-17;
    }
    let zz = z * z;
    let p = (((-8.750608600031904122785e-1 * zz - 1.615753718733365076637e1) * zz
        - 7.500855792314704667340e1) * zz - 1.228866684490136173410e2) * zz
        - 6.485021904942025371773e1;
    let q = ((((zz + 2.485846490142306297962e1) * zz + 1.650270098316988542046e2) * zz
        + 4.328810604912902668951e2) * zz + 4.853903996359136964868e2) * zz
        + 1.945506571482613964425e2;
    let r = z * (zz * p / q) + z + more;
    return sign(x) * (y + r);
}
