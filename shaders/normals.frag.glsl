// normals.frag.glsl — membership normals of compact IDs, one pixel per voxel (GPU start-up pass).
//
// The same rule as the CPU kernel (tagcast.renderer.normals._gradient_own_label) and as the
// raymarch's NORMALS_COMPUTED (shading.glsl, which computes it per object entry instead of
// storing it; one-picture renders of big volumes use that and skip this pass): for voxel v
// with ID L the normal is the gradient of the indicator "ID == L" smoothed by a Gaussian
// (sigma = 1 voxel, 5^3 support, derivative-of-Gaussian along one axis, Gaussian along the other
// two), clamp-to-edge at the volume borders.  Only voxels on an object boundary (some
// 26-neighbour holds another ID) get one; everything else, and a vanishing gradient, is 0.
// Encoding: octahedral in two bytes (the CPU kernel's _octahedral) — the unit vector projected
// onto |x| + |y| + |z| = 1, the lower half folded over the upper (sign 0 counts as +), each
// coordinate p * 127 + 128 rounded down or up (the pair that decodes closest), in [1, 255],
// written as byte / 255 into the R and G of
// an RGBA8 target.  The sums run in float32 here (float64 on the CPU), so a code can differ by
// one step where the exact value sits on a rounding edge (and, at the fold, by more in code but
// not in direction).
//
// The target is u_rows_per_layer * layers tall: pixel row r is voxel row y = r % ny of layer
// z = u_z0 + r / ny, so the bytes read back are already the (z, y, x) order of a 3D texture
// slab and go straight into the normals texture without touching the CPU.
#version 330 core

uniform usampler3D u_ids;       // compact IDs, texelFetch(ivec3(x, y, z))
uniform usampler3D u_uniform;   // per brick: 1 = its one-voxel-dilated footprint holds one ID
uniform bool u_has_uniform;
uniform int u_brick;
uniform ivec3 u_size;           // volume (nx, ny, nz)
uniform int u_z0;               // first z layer of this pass
uniform int u_reach;            // 1 (a uniform, so the driver cannot unroll the loops)
uniform float u_g[5];           // exp(-k^2 / 2), k = -2..2
uniform float u_d[5];           // k * exp(-k^2 / 2)

out vec4 frag;

vec3 oct_decode(vec2 code) {
    vec2 p = (code - 128.0) / 127.0;
    vec3 n = vec3(p, 1.0 - abs(p.x) - abs(p.y));
    if (n.z < 0.0) n.xy = (1.0 - abs(p.yx)) * vec2(p.x >= 0.0 ? 1.0 : -1.0, p.y >= 0.0 ? 1.0 : -1.0);
    return normalize(n);
}

uint id_at(ivec3 p) {
    return texelFetch(u_ids, clamp(p, ivec3(0), u_size - 1), 0).r;
}

void main() {
    // On llvmpipe (the shader runs on the CPU, 8 pixels per SIMD step) an `if` runs both sides
    // under a lane mask, but a loop stops as soon as no lane wants another iteration.  So the
    // work is put in loops whose bounds come from uniforms (u_reach, never unrolled) and from
    // per-pixel tests: pixels in one-ID bricks or away from a boundary cost a few instructions.
    int row = int(gl_FragCoord.y);
    ivec3 v = ivec3(int(gl_FragCoord.x), row % u_size.y, u_z0 + row / u_size.y);
    frag = vec4(0.0);
    bool flat_brick = u_has_uniform && texelFetch(u_uniform, v / max(u_brick, 1), 0).r != 0u;
    uint lab = id_at(v);
    int r1 = flat_brick ? -2 * u_reach : u_reach;  // the 26-neighbour test: none in a one-ID brick
    bool edge = false;
    for (int a = -u_reach; a <= r1 && !edge; ++a) {
        for (int b = -u_reach; b <= u_reach && !edge; ++b) {
            for (int c = -u_reach; c <= u_reach && !edge; ++c) {
                edge = id_at(v + ivec3(a, b, c)) != lab;
            }
        }
    }
    int r2 = edge ? 4 * u_reach : -1;           // the 5^3 gradient: boundary voxels only
    vec3 g = vec3(0.0);
    for (int a = 0; a <= r2; ++a) {
        for (int b = 0; b <= 4 * u_reach; ++b) {
            for (int c = 0; c <= 4 * u_reach; ++c) {
                if (id_at(v + ivec3(a - 2, b - 2, c - 2)) == lab) {
                    g += vec3(u_d[a] * u_g[b] * u_g[c], u_g[a] * u_d[b] * u_g[c], u_g[a] * u_g[b] * u_d[c]);
                }
            }
        }
    }
    float norm = length(g);
    if (norm > 1e-6) {
        vec2 p = g.xy / (abs(g.x) + abs(g.y) + abs(g.z));
        if (g.z < 0.0) p = (1.0 - abs(p.yx)) * vec2(p.x >= 0.0 ? 1.0 : -1.0, p.y >= 0.0 ? 1.0 : -1.0);
        // of the 4 codes around p * 127 + 128, the one that decodes closest (the "precise" variant)
        vec2 c0 = floor(p * 127.0 + 128.0);
        vec3 n = g / norm;
        vec2 best = clamp(c0, 1.0, 255.0);
        float best_dot = -2.0;
        for (int k = 0; k < 4; ++k) {
            vec2 c = clamp(c0 + vec2(k & 1, k >> 1), 1.0, 255.0);
            float d = dot(oct_decode(c), n);
            if (d > best_dot) { best_dot = d; best = c; }
        }
        frag = vec4(best / 255.0, 0.0, 0.0);
    }
}
