// The wgpu back-end's shader: the software rasteriser's projection and its Blinn–Phong
// shading (crate::shading::Shader::shade), per fragment.

struct Uniforms {
    // Rows of the world-to-camera rotation (right, up, forward).
    r0: vec4f,
    r1: vec4f,
    r2: vec4f,
    // The eye, in world coordinates.
    eye: vec4f,
    // 2f/W, 2f/H, the near depth.
    projection: vec4f,
    // The direction to a directional light (unit), and w = 1 for the headlight.
    light: vec4f,
    // Ambient, diffuse, specular, shininess.
    material: vec4f,
    // x = 1 to reflect the environment instead of the highlight.
    flags: vec4f,
}

@group(0) @binding(0) var<uniform> u: Uniforms;

struct VertexIn {
    @location(0) position: vec3f,
    @location(1) attr: vec3f,
    @location(2) albedo: vec3f,
    @location(3) uv: vec2f,
    @location(4) shading: f32,
}

struct VertexOut {
    @builtin(position) clip: vec4f,
    @location(0) world: vec3f,
    @location(1) attr: vec3f,
    @location(2) albedo: vec3f,
    @location(3) uv: vec2f,
    @location(4) @interpolate(flat) shading: u32,
}

fn to_camera(d: vec3f) -> vec3f {
    return vec3f(dot(u.r0.xyz, d), dot(u.r1.xyz, d), dot(u.r2.xyz, d));
}

@vertex
fn vs(v: VertexIn) -> VertexOut {
    let c = to_camera(v.position - u.eye.xyz);
    var out: VertexOut;
    // Pixel x = W/2 + f·x/w and y = H/2 − f·y/w, as View::project_camera; the depth is
    // near/w, so nearer is greater and the depth buffer holds 1/w scaled, as the software
    // rasteriser's does. Points nearer than `near` fall outside [0, 1] and are clipped.
    out.clip = vec4f(u.projection.x * c.x, u.projection.y * c.y, u.projection.z, c.z);
    out.world = v.position;
    out.attr = v.attr;
    out.albedo = v.albedo;
    out.uv = v.uv;
    out.shading = u32(v.shading + 0.5);
    return out;
}

fn unit_or_zero(v: vec3f) -> vec3f {
    let l = length(v);
    if l > 0.0 {
        return v / l;
    }
    return vec3f(0.0);
}

// crate::shading::environment: sky and floor with bands every 15° of elevation and 20° of
// azimuth, seen along the reflected direction in camera coordinates.
fn environment(r: vec3f) -> vec3f {
    let elevation = asin(clamp(r.y, -1.0, 1.0));
    let azimuth = atan2(r.x, r.z);
    var base = vec3f(0.3, 0.22, 0.15);
    if r.y >= 0.0 {
        base = vec3f(0.35 + 0.4 * r.y, 0.5 + 0.35 * r.y, 0.85);
    }
    let te = fract(elevation / radians(15.0));
    let ta = fract(azimuth / radians(20.0));
    var k = 1.0;
    if te < 0.12 {
        k = k * 0.25;
    }
    if ta < 0.12 {
        k = k * 0.25;
    }
    return base * k;
}

fn shade(p: vec3f, normal: vec3f, albedo: vec3f) -> vec3f {
    let v = unit_or_zero(u.eye.xyz - p);
    var n = unit_or_zero(normal);
    if dot(n, v) < 0.0 {
        n = -n;
    }
    var l = u.light.xyz;
    if u.light.w > 0.5 {
        l = v;
    }
    let ndl = max(dot(n, l), 0.0);
    let lit = u.material.x + u.material.y * ndl;
    if u.flags.x > 0.5 {
        let env = environment(to_camera(2.0 * dot(n, v) * n - v));
        return albedo * lit * 0.45 + 0.6 * env;
    }
    var spec = 0.0;
    if ndl > 0.0 {
        spec = u.material.z * pow(max(dot(n, unit_or_zero(l + v)), 0.0), u.material.w);
    }
    return albedo * lit + vec3f(spec);
}

@fragment
fn fs(i: VertexOut) -> @location(0) vec4f {
    if i.shading == 2u && dot(i.uv, i.uv) > 1.0 {
        discard;
    }
    if i.shading == 1u {
        return vec4f(clamp(i.attr, vec3f(0.0), vec3f(1.0)), 1.0);
    }
    return vec4f(clamp(shade(i.world, i.attr, i.albedo), vec3f(0.0), vec3f(1.0)), 1.0);
}
