// The lighting equation of docs/scene-format.md in f32, term for term as
// src/lighting.rs and src/light.rs write it (the same operations in the
// same order), with the contract's values where WGSL leaves a result
// undefined:
//
//   color = emission + ka * I_a
//         + sum_l f_att(d) * f_spot * I_l * (kd * max(0, N.L) + spec)
//   spec  = ks * max(0, N.H)^n, H = normalize(L + V)     (Blinn-Phong)
//   spec  = ks * max(0, R.V)^n, R = 2 (N.L) N - L        (Phong)
//   spec  = 0 where N.L <= 0
//
// Every mode's shader calls `shade`; nothing of the equation is written
// anywhere else.

const F32_MAX: f32 = 3.40282347e38;
const MIN_ATTENUATION_DENOMINATOR: f32 = 1e-12;
const KIND_DIRECTIONAL: u32 = 1u;
const KIND_AREA: u32 = 2u;
const MODEL_BLINN: u32 = 0u;

// x^y for x >= 0, with the contract's values: WGSL's pow is undefined at
// x = 0 (pow(0, 0) is commonly exp2(0 * -inf) = NaN) and for x < 0.
fn power(x: f32, y: f32) -> f32 {
    if (y == 0.0) {
        return 1.0; // x^0 = 1, 0^0 included
    }
    if (x <= 0.0) {
        return 0.0; // 0^y = 0 for y > 0
    }
    return pow(x, y);
}

// |a|, without the overflow or underflow of squaring components beyond
// 1e18 or below 1e-18 (the CPU's f32 length is computed in f64).
fn norm(a: vec3<f32>) -> f32 {
    let m = max(max(abs(a.x), abs(a.y)), abs(a.z));
    if (m > 1e18 || m < 1e-18) {
        if (m == 0.0 || m > F32_MAX) {
            return m;
        }
        let s = a / m;
        return m * sqrt(dot(s, s));
    }
    return sqrt(dot(a, a));
}

// True for a length a unit vector can be made with: > 0 and finite.
fn has_direction(len: f32) -> bool {
    return len > 0.0 && len <= F32_MAX;
}

// The unit vector along a; the zero vector if a has no direction.
fn direction(a: vec3<f32>) -> vec3<f32> {
    let len = norm(a);
    if (has_direction(len)) {
        return a / len;
    }
    return vec3<f32>(0.0);
}

// The view vector V at p: toward the eye.
fn view_vector(p: vec3<f32>) -> vec3<f32> {
    let v = direction(frame.eye - p);
    if (all(v == vec3<f32>(0.0))) {
        return frame.view_fallback;
    }
    return v;
}

// What reaches a shading point from one light sample.
struct Incident {
    // I_l * f_att(d) * f_spot, held at F32_MAX.
    intensity: vec3<f32>,
    // Unit vector toward the light; zero if the light sits on the point.
    dir: vec3<f32>,
}

// f_spot for the unit direction toward the light.
fn cone(light: Light, to_light: vec3<f32>) -> f32 {
    let cos_phi = -dot(to_light, light.axis);
    if (cos_phi >= light.cos_cutoff) {
        return power(max(cos_phi, 0.0), light.exponent);
    }
    return 0.0;
}

// Light::incident: sample s of the light, seen from p.
fn incident(light: Light, p: vec3<f32>, s: u32) -> Incident {
    if (light.kind == KIND_DIRECTIONAL) {
        return Incident(light.color, light.position);
    }
    var q = light.position;
    if (light.kind == KIND_AREA) {
        q = light_samples[light.first_sample + s].xyz;
    }
    let offset = q - p;
    let dist = norm(offset);
    var dir = vec3<f32>(0.0);
    if (has_direction(dist)) {
        dir = offset / dist;
    }
    let k = light.attenuation;
    let denom = k.x + dist * (k.y + dist * k.z);
    var scale = 1.0 / max(denom, MIN_ATTENUATION_DENOMINATOR);
    if (light.has_cone != 0u) {
        scale = scale * cone(light, dir);
    }
    return Incident(min(light.color * scale, vec3<f32>(F32_MAX)), dir);
}

// max(0, N.H)^n or max(0, R.V)^n, for N.L > 0; 0 where H has no
// direction (L = -V).
fn specular_factor(n: vec3<f32>, v: vec3<f32>, l: vec3<f32>, n_dot_l: f32, shininess: f32) -> f32 {
    var cosine: f32;
    if (frame.model == MODEL_BLINN) {
        let lv = l + v;
        let len = norm(lv);
        if (!has_direction(len)) {
            return 0.0;
        }
        cosine = dot(n, lv / len);
    } else {
        let r = n * (2.0 * n_dot_l) - l;
        cosine = dot(r, v);
    }
    // Rounding can push a cosine of unit vectors just past 1.
    return power(min(max(cosine, 0.0), 1.0), shininess);
}

// kd max(0, N.L) + spec, times the incident intensity; 0 where N.L <= 0.
fn direct(m: Material, n: vec3<f32>, v: vec3<f32>, inc: Incident) -> vec3<f32> {
    let n_dot_l = dot(n, inc.dir);
    if (n_dot_l <= 0.0) {
        return vec3<f32>(0.0);
    }
    var spec = 0.0;
    if (any(m.ks != vec3<f32>(0.0))) {
        spec = specular_factor(n, v, inc.dir, n_dot_l, m.shininess);
    }
    return (m.kd * n_dot_l + m.ks * spec) * inc.intensity;
}

// The equation at world point p with unit normal n (already negated for a
// two-sided back face) and unit view vector v, in material `material`,
// every light visible.
fn shade(p: vec3<f32>, n: vec3<f32>, v: vec3<f32>, material: u32) -> vec3<f32> {
    let m = materials[material];
    var color = m.emission + m.ka * frame.ambient;
    for (var i = 0u; i < frame.light_count; i++) {
        let light = lights[i];
        var count = 1u;
        if (light.kind == KIND_AREA) {
            count = max(light.samples, 1u);
        }
        var sum = vec3<f32>(0.0);
        for (var s = 0u; s < count; s++) {
            sum += direct(m, n, v, incident(light, p, s));
        }
        color += sum / f32(count);
    }
    return color;
}
