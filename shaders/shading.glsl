// shading.glsl — Phong lighting in eye space, normals, the transfer function, the cost heat map.
//
// Normals are gradients in voxel space carried to eye space by
// u_normal_to_eye = mat3(view) · transpose(world_to_voxel), which is right for any affine,
// anisotropic spacing included.  For an object the gradient is that of its smoothed membership:
// the Gaussian-smoothed (σ = 1 voxel) gradient of a voxel's own-object indicator, given to
// boundary voxels, trilinearly blended over the sampled cell's corners that hold the object.  Raw
// ID differences would give blocky facets.  Two sources of the same rule:
//   (default)          a per-voxel RG8 texture of octahedral codes (2 bytes a voxel), built at
//                      start-up (shaders/normals.frag.glsl or app/renderer/normals.py); one fetch
//                      per corner, the direction within 0.8° of the exact one
//   NORMALS_COMPUTED   no texture: the 8 corners' normals computed in float32 from the 6³ IDs
//                      around the cell when the ray enters an object (216 ID fetches, separable
//                      sums) — the exact pictures, no memory and no start-up pass, but on a CPU
//                      rasteriser several times the frame's cost (docs/performance.md, issue 19
//                      item 3)
// For the baseline/context, and with normals_from = intensity, it is the intensity gradient
// (central differences, h = 1 voxel).  Lighting is two-sided (the normal is turned towards the
// viewer) because a corner's gradient belongs to its own object, which may be the neighbour.

#include "ids.glsl"   // u_shape, and the cell the ID rule last read (g_cell_*) for membership_normal

uniform sampler3D u_intensity;  // normalised to [0, 1], LINEAR
uniform sampler2D u_tf;         // 256 x 1 RGBA over normalised intensity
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

#ifdef NORMALS_COMPUTED
// ---- membership normals, computed where they are used ------------------------------------
// The normal of voxel v with ID L is the gradient of the indicator "ID == L" smoothed by a
// Gaussian (sigma = 1 voxel, 5^3 support: derivative-of-Gaussian along one axis, Gaussian along
// the other two), clamp-to-edge, in float32 — given only to boundary voxels (some 26-neighbour
// holds another ID); elsewhere, and where it vanishes (|g| <= 1e-6), it is 0.  The normals of the
// 8 corners of a cell need the 6^3 IDs around it: they are read row by row (6 IDs along x), each
// row is reduced to the x-Gaussian and x-derivative at the two corner columns, and those are
// weighted by the Gaussian/derivative of the row's y and z offsets from each corner (separable:
// 216 fetches and ~40 vector operations per row for all 8 corners, instead of 8 x 125 fetches).
// In a brick cache (VIRTUAL_BRICKS) the normals are those of the level the cell's brick holds:
// the block is read on that level's grid (level-0 position (c << L) is level-L voxel c).

// exp(-k^2 / 2) and k exp(-k^2 / 2) for k = 1, 2 (tagcast.renderer.normals._G / _D in float32)
const float NG1 = 0.60653066, NG2 = 0.13533528, ND1 = 0.60653066, ND2 = 0.27067057;
// along y and z, row j of the block (corner c sits at row 2 + c): the weights of corners 0 and 1
const float GW0[6] = float[6](NG2, NG1, 1.0, NG1, NG2, 0.0);
const float GW1[6] = float[6](0.0, NG2, NG1, 1.0, NG1, NG2);
const float DW0[6] = float[6](-ND2, -ND1, 0.0, ND1, ND2, 0.0);
const float DW1[6] = float[6](0.0, -ND2, -ND1, 0.0, ND1, ND2);
const float NB0[6] = float[6](0.0, 1.0, 1.0, 1.0, 0.0, 0.0);   // the 26-neighbourhood's rows
const float NB1[6] = float[6](0.0, 0.0, 1.0, 1.0, 1.0, 0.0);

// Unit normals of the 8 voxels a + (dx, dy, dz) on level L's grid for the indicator "ID == id",
// corner k = dx + 2 dy in component k of (x_lo, y_lo, z_lo) for dz = 0 and of the _hi ones for
// dz = 1 — 0 for a voxel that is not a boundary voxel or has a vanishing gradient (its own ID
// must be `id` for the value to be its normal).
void corner_normals(ivec3 a, int L, uint id, out vec4 x_lo, out vec4 y_lo, out vec4 z_lo,
                    out vec4 x_hi, out vec4 y_hi, out vec4 z_hi) {
    vec4 gxl = vec4(0.0), gyl = vec4(0.0), gzl = vec4(0.0);
    vec4 gxh = vec4(0.0), gyh = vec4(0.0), gzh = vec4(0.0);
    vec4 bl = vec4(0.0), bh = vec4(0.0);   // > 0: some neighbour is not `id`
    ivec3 o = a - 2;
    for (int z = 0; z < 6; ++z) {
        vec2 wz = vec2(GW0[z], GW1[z]), dz = vec2(DW0[z], DW1[z]), nz = vec2(NB0[z], NB1[z]);
        for (int y = 0; y < 6; ++y) {
            ivec3 r = o + ivec3(0, y, z);
            float f0 = float(raw_id(ivec3(r.x, r.y, r.z) << L) == id);
            float f1 = float(raw_id(ivec3(r.x + 1, r.y, r.z) << L) == id);
            float f2 = float(raw_id(ivec3(r.x + 2, r.y, r.z) << L) == id);
            float f3 = float(raw_id(ivec3(r.x + 3, r.y, r.z) << L) == id);
            float f4 = float(raw_id(ivec3(r.x + 4, r.y, r.z) << L) == id);
            float f5 = float(raw_id(ivec3(r.x + 5, r.y, r.z) << L) == id);
            // x-Gaussian and x-derivative at the corner columns 2 and 3
            vec2 gx = vec2(NG2 * f0 + NG1 * f1 + f2 + NG1 * f3 + NG2 * f4,
                           NG2 * f1 + NG1 * f2 + f3 + NG1 * f4 + NG2 * f5);
            vec2 dx = vec2(ND1 * (f3 - f1) + ND2 * (f4 - f0), ND1 * (f4 - f2) + ND2 * (f5 - f1));
            vec2 zero = vec2(3.0 - f1 - f2 - f3, 3.0 - f2 - f3 - f4);   // > 0: a neighbour differs
            vec4 wy = vec4(GW0[y], GW0[y], GW1[y], GW1[y]);
            vec4 dy = vec4(DW0[y], DW0[y], DW1[y], DW1[y]);
            vec4 ny = vec4(NB0[y], NB0[y], NB1[y], NB1[y]);
            vec4 gx4 = gx.xyxy, dx4 = dx.xyxy;
            vec4 a1 = dx4 * wy, a2 = gx4 * dy, a3 = gx4 * wy;
            gxl += a1 * wz.x; gxh += a1 * wz.y;
            gyl += a2 * wz.x; gyh += a2 * wz.y;
            gzl += a3 * dz.x; gzh += a3 * dz.y;
            vec4 nb = zero.xyxy * ny;
            bl += nb * nz.x; bh += nb * nz.y;
        }
    }
    vec4 ll = sqrt(gxl * gxl + gyl * gyl + gzl * gzl), lh = sqrt(gxh * gxh + gyh * gyh + gzh * gzh);
    vec4 il = mix(vec4(0.0), 1.0 / max(ll, vec4(1e-30)), greaterThan(ll, vec4(1e-6)));
    vec4 ih = mix(vec4(0.0), 1.0 / max(lh, vec4(1e-30)), greaterThan(lh, vec4(1e-6)));
    il *= vec4(greaterThan(bl, vec4(0.0)));
    ih *= vec4(greaterThan(bh, vec4(0.0)));
    x_lo = gxl * il; y_lo = gyl * il; z_lo = gzl * il;
    x_hi = gxh * ih; y_hi = gyh * ih; z_hi = gzh * ih;
}

// The level whose grid the normals at level-0 voxel a are taken on: the one a's brick holds.
int normal_level(ivec3 a) {
#ifdef VIRTUAL_BRICKS
    int L = vb_entry(clamp(a, ivec3(0), u_shape - 1)).w;
    return L > 20 ? 0 : L;   // nothing resident (level 31): any grid, the IDs there are 0
#else
    return 0;
#endif
}

// The unit normal of the voxel v (level-0 coordinates) of its own ID.
vec3 voxel_normal(ivec3 v) {
    v = clamp(v, ivec3(0), u_shape - 1);
    int L = normal_level(v);
    vec4 xl, yl, zl, xh, yh, zh;
    corner_normals(v >> L, L, raw_id(v), xl, yl, zl, xh, yh, zh);
    return vec3(xl.x, yl.x, zl.x);
}

// The normal of object `id` at p: the trilinear blend of the normals of those corners of p's
// cell that hold `id`.  Blending across corners gives smooth shading (one normal per voxel alone
// lights every voxel as a flat facet), and leaving out corners of other objects keeps a hidden
// neighbour's normal — pointing the other way — from making dark speckles.  The cell is the one
// the sampling rule just read (g_cell_*); this runs once per object segment (dvr, iso) and per
// sample for contour objects.  Where the blend vanishes (opposite normals of a thin sheet) it is
// the nearest voxel's normal.  `nearest` reads no cell and uses the nearest voxel's normal.
vec3 membership_normal(vec3 p, uint id) {
#ifndef MODE_NEAREST
    if (g_cell_ok) {
        int L = normal_level(g_cell_a);
        ivec3 aL = g_cell_a >> L;
        // which level-L corner each level-0 corner falls in (0 or 1 per axis; always 1 at L = 0)
        vec3 up = vec3(((g_cell_a + 1) >> L) - aL);
        vec4 xl, yl, zl, xh, yh, zh;
        corner_normals(aL, L, id, xl, yl, zl, xh, yh, zh);
        vec4 wl = g_wlo * vec4(equal(g_clo, uvec4(id))), wh = g_whi * vec4(equal(g_chi, uvec4(id)));
        // level-0 corners whose level-L corner is the lower one along an axis take its normal
        if (up.z == 0.0) { xh = xl; yh = yl; zh = zl; }
        if (up.y == 0.0) { xl = xl.xyxy; yl = yl.xyxy; zl = zl.xyxy; xh = xh.xyxy; yh = yh.xyxy; zh = zh.xyxy; }
        if (up.x == 0.0) { xl = xl.xxzz; yl = yl.xxzz; zl = zl.xxzz; xh = xh.xxzz; yh = yh.xxzz; zh = zh.xxzz; }
        vec3 n = vec3(dot(wl, xl) + dot(wh, xh), dot(wl, yl) + dot(wh, yh), dot(wl, zl) + dot(wh, zh));
        if (dot(n, n) > 1e-12) return n;
        // the nearest voxel is a corner of the cell: when it holds `id` its normal is at hand
        ivec3 c = clamp(ivec3(floor(p + 0.5)) - g_cell_a, ivec3(0), ivec3(1));
        int k = c.x + 2 * c.y;
        bool hi = c.z == 1;
        if ((hi ? g_chi[k] : g_clo[k]) == id)
            return hi ? vec3(xh[k], yh[k], zh[k]) : vec3(xl[k], yl[k], zl[k]);
    }
#endif
    return voxel_normal(ivec3(floor(p + 0.5)));
}

#else   // the stored normals texture
uniform sampler3D u_normals;    // RG8: octahedral codes (1..255)/255 per voxel, first 0 = no gradient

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

// NORMALS_STORED: the normal of object `id` at p, the trilinear blend of the stored normals of those corners of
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
#endif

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
