// ids.glsl — reading the integer ID volume and the per-ID tables; the ID sampling rules.
//
// IDs are compact integers in an R8UI/R16UI texture read with texelFetch (integer textures cannot
// be filtered).  Voxel (i, j, k) has its centre at continuous voxel coordinate p = (i, j, k).
// Focus comes first: an ID whose LUT alpha is 0 (hidden or transparent) counts as anonymous 0
// BEFORE any interpolation, so hiding an object removes it without a halo.  The rules follow
// app/sampling_reference.py exactly (clamp-to-edge cells, corner order k = dx + 2dy + 4dz,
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
uniform sampler2D u_lut;       // rgba per compact ID; a = 0 means out of focus
uniform sampler2D u_objects;   // (mode, ramp low, ramp high, has ramp) per compact ID
uniform ivec3 u_shape;
uniform int u_table_width;

ivec2 table_texel(uint id) {
    int i = int(id);
    return ivec2(i % u_table_width, i / u_table_width);
}

vec4 lut_rgba(uint id) { return texelFetch(u_lut, table_texel(id), 0); }
vec4 object_props(uint id) { return texelFetch(u_objects, table_texel(id), 0); }

uint raw_id(ivec3 c) { return texelFetch(u_ids, clamp(c, ivec3(0), u_shape - 1), 0).r; }

uint focus_id(uint id) { return (id != 0u && lut_rgba(id).a > 0.0) ? id : 0u; }

uint sample_nearest(vec3 p) {
    return focus_id(raw_id(ivec3(floor(p + 0.5))));
}

// The 8 corners (raw IDs) and trilinear weights of p's clamp-to-edge cell.
void cell_corners(vec3 p, out uint c[8], out float w[8]) {
    vec3 q = clamp(p, vec3(0.0), vec3(u_shape - 1));
    ivec3 i0 = ivec3(floor(q));
    ivec3 i1 = min(i0 + 1, u_shape - 1);
    vec3 t = q - vec3(i0);
    for (int k = 0; k < 8; ++k) {
        bvec3 d = bvec3((k & 1) != 0, (k & 2) != 0, (k & 4) != 0);
        ivec3 ix = ivec3(d.x ? i1.x : i0.x, d.y ? i1.y : i0.y, d.z ? i1.z : i0.z);
        c[k] = texelFetch(u_ids, ix, 0).r;
        w[k] = (d.x ? t.x : 1.0 - t.x) * (d.y ? t.y : 1.0 - t.y) * (d.z ? t.z : 1.0 - t.z);
    }
}

// true when all 8 corners hold the same raw ID (a "simple" cell: no interpolation needed)
bool simple_cell(uint c[8]) {
    for (int k = 1; k < 8; ++k) if (c[k] != c[0]) return false;
    return true;
}

void focus_corners(inout uint c[8]) {
    for (int k = 0; k < 8; ++k) c[k] = focus_id(c[k]);
}

uint sample_snap(vec3 p) {
    uint c[8]; float w[8];
    cell_corners(p, c, w);
    if (simple_cell(c)) return focus_id(c[0]);
    focus_corners(c);
    uint mn = c[0], mx = c[0];
    for (int k = 1; k < 8; ++k) { mn = min(mn, c[k]); mx = max(mx, c[k]); }
    if (mn == mx) return mn;
    float span = float(mx - mn);
    float s = 0.0;
    for (int k = 0; k < 8; ++k) s += w[k] * (float(c[k] - mn) / span);
    return s > 0.5 ? mx : mn;
}

uint sample_membership(vec3 p) {
    uint c[8]; float w[8];
    cell_corners(p, c, w);
    if (simple_cell(c)) return focus_id(c[0]);
    focus_corners(c);
    float best = -1.0;
    uint best_id = 0u;
    for (int k = 0; k < 8; ++k) {
        float s = 0.0;
        for (int j = 0; j < 8; ++j) s += (c[j] == c[k]) ? w[j] : 0.0;
        if (s > best || (s == best && c[k] < best_id)) { best = s; best_id = c[k]; }
    }
    return best_id;
}

vec4 sample_rgba(vec3 p) {
    uint c[8]; float w[8];
    cell_corners(p, c, w);
    vec4 col = vec4(0.0);
    for (int k = 0; k < 8; ++k) {
        uint f = focus_id(c[k]);
        col += w[k] * lut_rgba(f);   // row 0 (anonymous) is transparent black
    }
    return col;
}

// Trilinear membership of object `id` at p (the smoothed indicator its normals come from).
float membership_of(vec3 p, uint id) {
    uint c[8]; float w[8];
    cell_corners(p, c, w);
    float m = 0.0;
    for (int k = 0; k < 8; ++k) m += (c[k] == id) ? w[k] : 0.0;
    return m;
}
