// The one shader of the 3-D view: Lambert + ambient under one directional light, or flat colour.
// Kept to what WebGL2 can run: uniform buffers only, vertex attributes, no storage buffers.

struct Frame {
    view_proj: mat4x4<f32>,
    // Unit direction towards the light, world frame (w unused).
    light_dir: vec4<f32>,
    // Eye position, world frame (w unused).
    eye: vec4<f32>,
    // x: ambient, y: diffuse weight.
    shading: vec4<f32>,
};

struct Draw {
    model: mat4x4<f32>,
    // Linear RGB and alpha.
    color: vec4<f32>,
    // x: how much the light shapes the colour (1 lit, 0 flat).
    params: vec4<f32>,
};

@group(0) @binding(0) var<uniform> frame: Frame;
@group(1) @binding(0) var<uniform> draw: Draw;

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) world: vec3<f32>,
};

@vertex
fn vs_main(@location(0) position: vec3<f32>, @location(1) normal: vec3<f32>) -> VsOut {
    let world = draw.model * vec4<f32>(position, 1.0);
    var out: VsOut;
    out.clip = frame.view_proj * world;
    // Model matrices are rotations, translations and uniform scales, so this keeps normals normal.
    out.normal = (draw.model * vec4<f32>(normal, 0.0)).xyz;
    out.world = world.xyz;
    return out;
}

// The sRGB transfer function: the target is a plain (non-sRGB) RGBA8 texture, as egui expects.
fn srgb_from_linear(c: vec3<f32>) -> vec3<f32> {
    let lo = c * 12.92;
    let hi = 1.055 * pow(max(c, vec3<f32>(0.0031308)), vec3<f32>(1.0 / 2.4)) - 0.055;
    return select(hi, lo, c <= vec3<f32>(0.0031308));
}

@fragment
fn fs_main(in: VsOut) -> @location(0) vec4<f32> {
    var shade = 1.0;
    let len = length(in.normal);
    if (len > 1e-6) {
        // Two-sided: turn the normal towards the eye, so winding never matters.
        var n = in.normal / len;
        if (dot(n, frame.eye.xyz - in.world) < 0.0) {
            n = -n;
        }
        let lambert = max(dot(n, frame.light_dir.xyz), 0.0);
        shade = frame.shading.x + frame.shading.y * lambert;
    }
    let lit = mix(1.0, shade, draw.params.x);
    let rgb = clamp(draw.color.rgb * lit, vec3<f32>(0.0), vec3<f32>(1.0));
    return vec4<f32>(srgb_from_linear(rgb), draw.color.a);
}
