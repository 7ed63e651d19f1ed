// Shaded triangle meshes straight from the tessellator's buffers (8 f32 per
// vertex: position, normal, uv), and flat translucent fills in the same
// vertex layout.

struct Surface {
    // Straight (not premultiplied) colour of the surface or fill.
    color: vec4<f32>,
}

@group(1) @binding(0) var<uniform> surface: Surface;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
}

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
}

@vertex
fn vs_mesh(vertex: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = to_tile(frame.view_proj * vec4<f32>(vertex.position, 1.0));
    out.world = vertex.position;
    out.normal = vertex.normal;
    return out;
}

fn towards_viewer(world: vec3<f32>) -> vec3<f32> {
    if frame.eye.w > 0.5 {
        let d = frame.eye.xyz - world;
        let len = length(d);
        if len > 0.0 {
            return d / len;
        }
    }
    return frame.eye.xyz;
}

// Two-sided Blinn-Phong with a key and a fill light fixed to the camera.
// Lighting is computed on linear colour and encoded as sRGB on output.
@fragment
fn fs_mesh(in: VertexOut) -> @location(0) vec4<f32> {
    let view = towards_viewer(in.world);
    var n = in.normal;
    let len = length(n);
    if len > 0.0 {
        n = n / len;
    } else {
        n = view;
    }
    // Two-sided: the side facing the viewer is the lit one, whatever the
    // patch's orientation.
    if dot(n, view) < 0.0 {
        n = -n;
    }
    let base = pow(surface.color.rgb, vec3<f32>(2.2));
    let key = frame.key_light.xyz;
    let fill = frame.fill_light.xyz;
    let diffuse = 0.75 * max(dot(n, key), 0.0) + 0.3 * max(dot(n, fill), 0.0);
    let half_vector = normalize(key + view);
    let specular = 0.35 * pow(max(dot(n, half_vector), 0.0), 48.0);
    let ambient = 0.12;
    let linear = base * (ambient + diffuse) + vec3<f32>(specular);
    let encoded = pow(clamp(linear, vec3<f32>(0.0), vec3<f32>(1.0)), vec3<f32>(1.0 / 2.2));
    return vec4<f32>(encoded, 1.0);
}

// Translucent flat fills (e.g. a convex hull), premultiplied for blending.
@fragment
fn fs_fill(in: VertexOut) -> @location(0) vec4<f32> {
    return vec4<f32>(surface.color.rgb * surface.color.a, surface.color.a);
}
