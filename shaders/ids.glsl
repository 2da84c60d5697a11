// ids.glsl — reading the integer ID volume and the per-ID tables; the ID sampling rules.
//
// IDs are compact integers in an R8UI/R16UI texture read with texelFetch (integer textures cannot
// be filtered).  Voxel (i, j, k) has its centre at continuous voxel coordinate p = (i, j, k).
// Focus comes first: an ID whose LUT alpha is 0 (hidden or transparent) counts as anonymous 0
// BEFORE any interpolation, so hiding an object removes it without a halo.  The rules follow
// app/renderer/sampling_reference.py exactly (clamp-to-edge cells, corner order k = dx + 2dy + 4dz,
// ties to the smaller ID); the tests compare the two at sample points.
//
//   nearest     the ID of the nearest voxel (exact .5 rounds up, like GL_NEAREST)
//   snap        the paper's rule: a simple cell (8 equal corners) gives its ID; otherwise the
//               corner IDs are normalised to [0, 1] between the cell's min and max ID,
//               interpolated trilinearly and snapped at the universal threshold 0.5
//   membership  per distinct corner ID the sum of its trilinear weights; the largest wins
//               (equals snap for two objects, right for three or more)
//   rgba        (for comparison) interpolate the corners' LUT colours — gives colours of no object

uniform usampler3D u_ids;
#ifdef VIRTUAL_BRICKS
#include "virtual_bricks.glsl"
#define ID_FETCH(c) texelFetch(u_ids, vb_texel(c), 0).r
#else
#define ID_FETCH(c) texelFetch(u_ids, c, 0).r
#endif
uniform sampler2D u_lut;       // rgba per compact ID; a = 0 means out of focus
uniform sampler2D u_objects;   // (mode, ramp low, ramp high, has ramp) per compact ID
uniform ivec3 u_shape;
// Per-ID tables are N x 1, or wrapped to 4096 columns beyond 4096 IDs.  Bit operations, not
// % and /: integer division has no SIMD instruction on a CPU rasteriser and costs per lane.
ivec2 table_texel(uint id) {
    return ivec2(int(id & 4095u), int(id >> 12));
}

vec4 lut_rgba(uint id) { return texelFetch(u_lut, table_texel(id), 0); }
vec4 object_props(uint id) { return texelFetch(u_objects, table_texel(id), 0); }

uint raw_id(ivec3 c) { return ID_FETCH(clamp(c, ivec3(0), u_shape - 1)); }

// False while the ray is in a brick whose IDs are all in focus (or 0): the focus look-ups are
// then the identity and are left out (set per brick by the raymarch loop when SKIP is on).
bool g_need_focus = true;

// FOCUS_MAP is defined only when some object present in the labels is out of focus; otherwise
// the map is the identity and not compiled in at all.
uint focus_id(uint id) {
#ifdef FOCUS_MAP
    if (!g_need_focus) return id;
    return (id != 0u && lut_rgba(id).a > 0.0) ? id : 0u;
#else
    return id;
#endif
}

uint sample_nearest(vec3 p) {
    return focus_id(raw_id(ivec3(floor(p + 0.5))));
}

// The 8 corners (raw IDs) and trilinear weights of p's clamp-to-edge cell, corner k in
// component k of (lo, hi): k = dx + 2dy + 4dz.  Written out without arrays or loops on purpose —
// a CPU rasteriser (llvmpipe) turns indexed arrays it cannot unroll into slow scratch memory.
// The last cell read (for picking a shading normal from a corner without fetching again).
bool g_cell_ok = false;
ivec3 g_cell_a = ivec3(0);
uvec4 g_clo = uvec4(0u), g_chi = uvec4(0u);
vec4 g_wlo = vec4(0.0), g_whi = vec4(0.0);

void cell_corners(vec3 p, out uvec4 clo, out uvec4 chi, out vec4 wlo, out vec4 whi) {
    vec3 q = clamp(p, vec3(0.0), vec3(u_shape - 1));
    ivec3 a = ivec3(floor(q));
    ivec3 b = min(a + 1, u_shape - 1);
    vec3 t = q - vec3(a);
    clo = uvec4(ID_FETCH(ivec3(a.x, a.y, a.z)), ID_FETCH(ivec3(b.x, a.y, a.z)),
                ID_FETCH(ivec3(a.x, b.y, a.z)), ID_FETCH(ivec3(b.x, b.y, a.z)));
    chi = uvec4(ID_FETCH(ivec3(a.x, a.y, b.z)), ID_FETCH(ivec3(b.x, a.y, b.z)),
                ID_FETCH(ivec3(a.x, b.y, b.z)), ID_FETCH(ivec3(b.x, b.y, b.z)));
    vec4 wxy = vec4((1.0 - t.x) * (1.0 - t.y), t.x * (1.0 - t.y), (1.0 - t.x) * t.y, t.x * t.y);
    wlo = wxy * (1.0 - t.z);
    whi = wxy * t.z;
    g_cell_ok = true;
    g_cell_a = a;
    g_clo = clo; g_chi = chi; g_wlo = wlo; g_whi = whi;
}

// true when all 8 corners hold the same ID (a "simple" cell: no interpolation needed)
bool simple_cell(uvec4 clo, uvec4 chi) {
    uvec4 first = uvec4(clo.x);
    return all(equal(clo, first)) && all(equal(chi, first));
}

uvec4 focus4(uvec4 c) {
    return uvec4(focus_id(c.x), focus_id(c.y), focus_id(c.z), focus_id(c.w));
}

// Read p's cell.  A simple cell (all 8 corners agree) returns false with its (focus-mapped) ID
// in `simple`; a complex one returns true with unfocused corner IDs already mapped to 0.
bool read_complex_cell(vec3 p, out uvec4 clo, out uvec4 chi, out vec4 wlo, out vec4 whi,
                       out uint simple) {
    cell_corners(p, clo, chi, wlo, whi);
    simple = 0u;
    if (simple_cell(clo, chi)) { simple = focus_id(clo.x); return false; }
#ifdef FOCUS_MAP
    if (g_need_focus) { clo = focus4(clo); chi = focus4(chi); }
#endif
    return true;
}

uint sample_snap(vec3 p) {
    uvec4 clo, chi; vec4 wlo, whi; uint simple;
    if (!read_complex_cell(p, clo, chi, wlo, whi, simple)) return simple;
    uvec4 m4 = min(clo, chi), x4 = max(clo, chi);
    uint mn = min(min(m4.x, m4.y), min(m4.z, m4.w));
    uint mx = max(max(x4.x, x4.y), max(x4.z, x4.w));
    if (mn == mx) return mn;
    float span = float(mx - mn);
    // Σ w_k (c_k − mn) / (mx − mn), from the differences (exact for IDs up to 65535)
    float s = dot(wlo, vec4(clo - uvec4(mn)) / span) + dot(whi, vec4(chi - uvec4(mn)) / span);
    return s > 0.5 ? mx : mn;
}

// summed weight of the corners holding `id`
float weight_of(uint id, uvec4 clo, uvec4 chi, vec4 wlo, vec4 whi) {
    return dot(wlo, vec4(equal(clo, uvec4(id)))) + dot(whi, vec4(equal(chi, uvec4(id))));
}

uint sample_membership(vec3 p) {
    uvec4 clo, chi; vec4 wlo, whi; uint simple;
    if (!read_complex_cell(p, clo, chi, wlo, whi, simple)) return simple;
    // score of corner k = summed weight of all corners holding the same ID, from the 28 pairwise
    // equalities computed as 10 vector compares over rotations (no loops, no arrays)
    vec4 slo = wlo, shi = whi;
    vec4 e1 = vec4(equal(clo, clo.yzwx)), e2 = vec4(equal(clo, clo.zwxy)), e3 = vec4(equal(clo, clo.wxyz));
    slo += wlo.yzwx * e1 + wlo.zwxy * e2 + wlo.wxyz * e3;
    vec4 f1 = vec4(equal(chi, chi.yzwx)), f2 = vec4(equal(chi, chi.zwxy)), f3 = vec4(equal(chi, chi.wxyz));
    shi += whi.yzwx * f1 + whi.zwxy * f2 + whi.wxyz * f3;
    // lo corner i vs hi corner i + r (mod 4); the same equalities seen from the hi side are
    // the lo-side vectors rotated back by r
    vec4 g0 = vec4(equal(clo, chi)), g1 = vec4(equal(clo, chi.yzwx));
    vec4 g2 = vec4(equal(clo, chi.zwxy)), g3 = vec4(equal(clo, chi.wxyz));
    slo += whi * g0 + whi.yzwx * g1 + whi.zwxy * g2 + whi.wxyz * g3;
    shi += wlo * g0 + wlo.wxyz * g1.wxyz + wlo.zwxy * g2.zwxy + wlo.yzwx * g3.yzwx;
    float best = max(max(max(slo.x, slo.y), max(slo.z, slo.w)), max(max(shi.x, shi.y), max(shi.z, shi.w)));
    // tie → the smaller ID: among the corners with the best score take the minimum ID
    // (IDs ≤ 65535 are exact in float; mix() over uvec4 would need GLSL 4.5)
    vec4 lo_best = mix(vec4(1e9), vec4(clo), equal(slo, vec4(best)));
    vec4 hi_best = mix(vec4(1e9), vec4(chi), equal(shi, vec4(best)));
    vec4 m = min(lo_best, hi_best);
    return uint(min(min(m.x, m.y), min(m.z, m.w)));
}

vec4 sample_rgba(vec3 p) {
    uvec4 clo, chi; vec4 wlo, whi;
    cell_corners(p, clo, chi, wlo, whi);
#ifdef FOCUS_MAP
    if (g_need_focus) { clo = focus4(clo); chi = focus4(chi); }
#endif
    // row 0 (anonymous) is transparent black
    return wlo.x * lut_rgba(clo.x) + wlo.y * lut_rgba(clo.y) + wlo.z * lut_rgba(clo.z) + wlo.w * lut_rgba(clo.w)
         + whi.x * lut_rgba(chi.x) + whi.y * lut_rgba(chi.y) + whi.z * lut_rgba(chi.z) + whi.w * lut_rgba(chi.w);
}
