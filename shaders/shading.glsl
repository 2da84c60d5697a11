// shading.glsl — Phong lighting in eye space, normals, the transfer function, the cost heat map.
//
// Normals are gradients in voxel space carried to eye space by
// u_normal_to_eye = mat3(view) · transpose(world_to_voxel), which is right for any affine,
// anisotropic spacing included.  For an object the gradient is that of its smoothed membership:
// the Gaussian-smoothed (σ = 1 voxel) gradient of the nearest voxel's own-object indicator,
// precomputed per boundary voxel on the CPU (app/renderer/normals.py).  Raw ID differences would give
// blocky facets, and 48 ID fetches per object entry are too slow on a CPU rasteriser.  For the
// baseline/context, and with normals_from = intensity, it is the intensity gradient (central
// differences, h = 1 voxel).  Lighting is two-sided (the normal is turned towards the viewer)
// because the stored gradient belongs to the nearest voxel's object, which may be the neighbour.

#include "ids.glsl"   // u_shape, and the cell the ID rule last read (g_cell_*) for membership_normal

uniform sampler3D u_intensity;  // normalised to [0, 1], LINEAR
uniform sampler2D u_tf;         // 256 x 1 RGBA over normalised intensity
uniform sampler3D u_normals;    // RG8: octahedral codes (1..255)/255 per voxel, first 0 = no gradient
uniform mat3 u_normal_to_eye;
uniform vec3 u_light_eye;       // normalised light direction, eye space (towards the light)
uniform vec4 u_phong;           // ambient, diffuse, specular, shininess

float intensity_at(vec3 p) {
#ifdef VIRTUAL_BRICKS
    return texture(u_intensity, vb_coord(p, u_shape, vec3(textureSize(u_intensity, 0)))).r;
#else
    return texture(u_intensity, (p + 0.5) / vec3(u_shape)).r;
#endif
}

vec4 transfer(float v) {
    return texture(u_tf, vec2(v * (255.0 / 256.0) + 0.5 / 256.0, 0.5));
}

vec3 intensity_gradient(vec3 p) {
    return vec3(intensity_at(p + vec3(1, 0, 0)) - intensity_at(p - vec3(1, 0, 0)),
                intensity_at(p + vec3(0, 1, 0)) - intensity_at(p - vec3(0, 1, 0)),
                intensity_at(p + vec3(0, 0, 1)) - intensity_at(p - vec3(0, 0, 1))) * 0.5;
}

// The stored normal: two octahedral codes (app/renderer/normals.py, Cigolle et al. 2014) — the
// unit vector's projection onto |x| + |y| + |z| = 1, the lower half folded over the upper.
vec3 decode_normal(ivec3 v) {
#ifdef VIRTUAL_BRICKS
    vec2 e = texelFetch(u_normals, vb_texel(v), 0).rg;
#else
    vec2 e = texelFetch(u_normals, v, 0).rg;
#endif
    if (e.r == 0.0) return vec3(0.0);               // inside an object: no gradient stored
    vec2 p = (floor(e * 255.0 + 0.5) - 128.0) / 127.0;
    vec3 n = vec3(p, 1.0 - abs(p.x) - abs(p.y));
    if (n.z < 0.0) n.xy = (1.0 - abs(n.yx)) * vec2(p.x >= 0.0 ? 1.0 : -1.0, p.y >= 0.0 ? 1.0 : -1.0);
    return normalize(n);
}

// The normal of object `id` at p: the trilinear blend of the stored normals of those corners of
// p's cell that hold `id`.  Blending across corners gives smooth shading (one stored normal per
// voxel alone lights every voxel as a flat facet), and leaving out corners of other objects
// keeps a hidden neighbour's normal — pointing the other way — from making dark speckles.  The
// cell is the one the sampling rule just read (g_cell_*), so this costs no extra ID fetches;
// it runs once per object segment (dvr, iso), not per sample.  `nearest` reads no cell and uses
// the nearest voxel's normal.
vec3 membership_normal(vec3 p, uint id) {
#ifndef MODE_NEAREST
    if (g_cell_ok) {
        vec3 n = vec3(0.0);
        for (int k = 0; k < 4; ++k) {
            ivec3 off = ivec3(k & 1, (k >> 1) & 1, 0);
            if (g_clo[k] == id) n += g_wlo[k] * decode_normal(min(g_cell_a + off, u_shape - 1));
            if (g_chi[k] == id) n += g_whi[k] * decode_normal(min(g_cell_a + off + ivec3(0, 0, 1), u_shape - 1));
        }
        if (dot(n, n) > 1e-12) return n;
    }
#endif
    return decode_normal(clamp(ivec3(floor(p + 0.5)), ivec3(0), u_shape - 1));
}

// Eye-space unit normal facing the viewer (view_eye points from the sample to the eye).
// A zero gradient (inside a uniform region) gives the view direction itself: fully lit, flat.
vec3 eye_normal(vec3 grad_vox, vec3 view_eye) {
    vec3 n = u_normal_to_eye * (-grad_vox);
    float len = length(n);
    if (len < 1e-6) return view_eye;
    n /= len;
    return dot(n, view_eye) < 0.0 ? -n : n;
}

vec3 phong(vec3 colour, vec3 n, vec3 view_eye) {
    float diff = max(dot(n, u_light_eye), 0.0);
    vec3 r = reflect(-u_light_eye, n);
    float spec = pow(max(dot(r, view_eye), 0.0), u_phong.w);
    return colour * (u_phong.x + u_phong.y * diff) + vec3(u_phong.z * spec);
}

// blue → cyan → green → yellow → red over t in [0, 1]
vec3 heat(float t) {
    t = clamp(t, 0.0, 1.0);
    return clamp(vec3(1.5 - abs(4.0 * t - 3.0), 1.5 - abs(4.0 * t - 2.0), 1.5 - abs(4.0 * t - 1.0)),
                 0.0, 1.0);
}
