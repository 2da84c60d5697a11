// raymarch.frag.glsl — tagged direct volume rendering by ray casting (one loop, #defined modes).
//
// Every pixel casts a ray from the eye through its centre.  The ray is built in patient space
// (RAS millimetres) from the inverse view-projection matrix and carried into voxel space by the
// inverse affine, so voxel spacing and orientation are honoured: a sphere in millimetres looks
// round whatever the voxel size.  The ray is clipped to the volume's box (voxel centres at
// integer coordinates, faces at -0.5 and n - 0.5) intersected with the crop box, and sampled at
// t = k · Δs for integer k — a step grid anchored at the ray's origin, in millimetres, so that
// jumping over empty bricks can land back on exactly the same samples.
//
// At each sample one of the sampling rules (ids.glsl) is applied, chosen at compile time:
//   MODE_BASELINE    standard ray casting: trilinear intensity through one global 1D transfer
//                    function (the paper's comparator and the context renderer)
//   MODE_RGBA        interpolate the 8 corners' LUT colours (what standard ray casting of a label
//                    volume does — it produces colours that belong to no object)
//   MODE_NEAREST / MODE_SNAP / MODE_MEMBERSHIP   an ID first, and only then the LUT: crisp
//                    boundaries and no blended colour bands.
//
// Two-level compositing (Hauser 2001; the paper's Fig. 15): outside objects the global pass does
// nothing (or, with CONTEXT, draws anonymous/unfocused voxels faintly through the baseline transfer
// function).  When the ray enters an object a local buffer starts and accumulates with that
// object's own mode — dvr (front to back with its RGBA), mip (maximum intensity inside the
// object), iso (first hit: an opaque shaded surface, whatever the LUT alpha), contour
// (silhouette-weighted) — and on leaving the object the local result is composited ONCE into the global buffer.
//
// Opacity is defined per voxel-length step and corrected for the actual step,
// α' = 1 − (1 − α)^(Δs/Δs₀), so the picture does not change when the step does (the renderer
// uploads LUT and transfer-function alphas already corrected).  Rays stop when the accumulated
// alpha passes u_ert (early ray termination).  With SHADING, dvr and iso objects are lit with the
// normal where the ray entered them (a surface look; inside an object there is no gradient),
// contour objects use the normal at every sample for their silhouette weight.
//
// SKIP: exact ID-based space skipping on a fine grid of SKIP_CELL³-voxel cells (2³ at 256³;
// app/renderer/skip_cells.py).  u_bricks holds one code per cell, bit 0 clear unless the cell's
// footprint holds an in-focus ID.  The footprint is exact: a sample whose clamped position q lies
// in cell c reads voxels floor(q) and floor(q) + 1 (nearest reads one of them), i.e. voxels
// c·C .. (c + 1)·C per axis — with C a power of two, q / C is exact, so no rounding escapes it.
// A sample in a cell with bit 0 clear can only see out-of-focus IDs, which count as anonymous, so
// all samples up to the ray's exit from the empty region are skipped and marching resumes at the
// next k on the grid: the image with skipping equals the image without.  The empty region is
// hierarchical: such a cell's code carries its chessboard distance d to the nearest visible cell,
// so the ray leaves the whole empty (2d − 1)³-cell box around it in one jump — far from objects
// a few jumps cross the volume, near them the ray lands within one cell of a visible surface.
// The same per-cell code also says whether the cell holds an out-of-focus ID (if not, the
// per-corner focus look-ups are skipped) and, when its footprint holds a single ID, which one —
// every rule returns that ID there, so samples in such a cell read neither the ID texture nor the
// LUT's focus.  MODE_BASELINE skips on the bricks of intensity ranges instead (SKIP_CELL = the
// brick size, bit 0 set where the transfer function is visible over the brick's range).
//
// Structure: main() reads build_ray → clip_ray → march → write_outputs.  march() walks the step
// grid; per sample it asks skip_empty_cells (SKIP) whether to jump, then calls sample_step, which
// is the mode's step function — baseline_step, rgba_step or id_step (ID rule, then the two-level
// compositing through begin_segment / object_sample / end_segment) — returning true at early ray
// termination.
//
// Outputs: colour (premultiplied front-to-back result over the background) and an integer
// target (the compact ID contributing most opacity to the pixel, samples taken, samples inside visible objects, samples
// skipped) for picking, the cost view and the benchmark.  COST_VIEW paints samples per pixel as a
// heat map instead of the picture.
#version 330 core

#include "ids.glsl"
#include "shading.glsl"

uniform usampler3D u_bricks;
uniform ivec3 u_skip_grid;    // cells per axis (SKIP)
uniform mat4 u_inv_view_proj;   // clip -> world (mm)
uniform mat4 u_world_to_vox;
uniform mat3 u_world_to_eye;    // rotation part of the view matrix (directions)
uniform vec4 u_viewport;        // x, y, w, h of this pass's target
uniform float u_step_mm;        // Δs in millimetres
uniform float u_step_rel;       // Δs / Δs₀ (step in reference voxels): the opacity exponent
uniform vec3 u_box_lo;          // crop box in voxel coordinates
uniform vec3 u_box_hi;
uniform float u_ert;
uniform vec4 u_background;
uniform float u_context_opacity;
uniform float u_cost_scale;     // samples that map to the top of the heat map

layout(location = 0) out vec4 f_color;
layout(location = 1) out uvec4 f_info;

float correct_alpha(float a) {
    return 1.0 - pow(max(1.0 - a, 0.0), u_step_rel);
}

// The LUT and the transfer function arrive already step-corrected (done once on the CPU, not
// per sample); surfaces (iso) and mip want the object's alpha as the user set it.
float uncorrect_alpha(float a) {
    return 1.0 - pow(max(1.0 - a, 0.0), 1.0 / u_step_rel);
}

// ---- two-level compositing state ------------------------------------------------------------
vec4 g_acc = vec4(0.0);      // global buffer (premultiplied)
uint g_seg = 0u;             // object of the open local segment, 0 = none
int g_seg_mode = 0;
vec4 g_loc = vec4(0.0);      // local buffer (premultiplied)
float g_loc_max = 0.0;       // mip: max intensity so far
bool g_loc_done = false;     // iso: surface already hit
vec3 g_seg_normal = vec3(0.0, 0.0, 1.0);
vec3 g_seg_colour = vec3(0.0);  // the object's colour shaded with the entry normal
vec4 g_seg_rgba = vec4(0.0);
vec4 g_seg_props = vec4(0.0);
float g_seg_alpha = 0.0;     // the object's step-corrected alpha (constant along the segment)
uint g_pick_id = 0u;         // the object contributing most to this pixel (picking)
float g_pick_w = 0.0;        // its contribution: the share of the pixel's opacity it gave

// Picking returns what the user sees: the object with the largest contribution, not the first
// one the ray meets (a skin at alpha 0.03 in front of a kidney gives the kidney).
void note_contribution(uint id, float w) {
    if (id != 0u && w > g_pick_w) { g_pick_id = id; g_pick_w = w; }
}

float ramp_factor(vec4 props, float v) {
    if (props.w < 0.5) return 1.0;
    return clamp((v - props.y) / max(props.z - props.y, 1e-6), 0.0, 1.0);
}

void end_segment() {
    if (g_seg == 0u) return;
#ifdef HAS_MIP
    if (g_seg_mode == 1) {   // mip: the object's colour at its maximum intensity, once
        float b = (g_seg_props.w > 0.5) ? ramp_factor(g_seg_props, g_loc_max) : g_loc_max;
        float a = uncorrect_alpha(g_seg_rgba.a) * b;
        g_loc = vec4(g_seg_rgba.rgb * a, a);
    }
#endif
    note_contribution(g_seg, (1.0 - g_acc.a) * g_loc.a);
    g_acc += (1.0 - g_acc.a) * g_loc;
    g_seg = 0u;
}

vec3 object_normal(vec3 p, uint id) {
#ifdef NORMALS_INTENSITY
    return intensity_gradient(p);
#else
    return membership_normal(p, id);
#endif
}

void begin_segment(uint id, vec3 p, vec3 view_eye) {
    g_seg = id;
    g_seg_rgba = lut_rgba(id);
#if defined(HAS_MIP) || defined(HAS_ISO) || defined(HAS_CONTOUR) || defined(HAS_RAMP)
    g_seg_props = object_props(id);
    g_seg_mode = int(g_seg_props.x + 0.5);
#else
    g_seg_mode = 0;  // every object in focus is dvr without a ramp
#endif
    g_seg_alpha = g_seg_rgba.a;
    g_loc = vec4(0.0);
    g_loc_max = 0.0;
    g_loc_done = false;
    g_seg_colour = g_seg_rgba.rgb;
}

#if defined(SHADING) && (defined(HAS_DVR) || defined(HAS_ISO))
#define SHADED_ENTRY
// dvr and iso shade the whole segment with the normal where the ray entered the object (its
// surface); inside a uniform object the membership gradient is zero anyway.
bool entry_needs_normal() { return g_seg_mode == 0 || g_seg_mode == 2; }

void shade_segment(vec3 p, vec3 view_eye) {
    if (entry_needs_normal()) g_seg_normal = eye_normal(object_normal(p, g_seg), view_eye);
    g_seg_colour = phong(g_seg_rgba.rgb, g_seg_normal, view_eye);
}
#endif

// Only the object modes some in-focus object uses are compiled in (HAS_DVR, HAS_MIP, HAS_ISO,
// HAS_CONTOUR, HAS_RAMP): on a CPU rasteriser every branch a SIMD group enters costs all lanes.
void object_sample(vec3 p, vec3 view_eye) {
    vec4 c = g_seg_rgba;
#ifdef HAS_DVR
    if (g_seg_mode == 0) {            // dvr
        float a = g_seg_alpha;
#ifdef HAS_RAMP
        if (g_seg_props.w > 0.5) a *= ramp_factor(g_seg_props, intensity_at(p));
#endif
        g_loc += (1.0 - g_loc.a) * vec4(g_seg_colour * a, a);
    }
#endif
#ifdef HAS_MIP
    if (g_seg_mode == 1) {            // mip
        g_loc_max = max(g_loc_max, intensity_at(p));
    }
#endif
#ifdef HAS_ISO
    if (g_seg_mode == 2 && !g_loc_done) {  // iso: the first hit is an opaque surface
        // (the LUT alpha only says whether the object is shown: 0 takes it out of focus before
        // it gets here); with a ramp the surface is the first sample past the ramp's low end
        bool hit = true;
#ifdef HAS_RAMP
        if (g_seg_props.w > 0.5) hit = ramp_factor(g_seg_props, intensity_at(p)) > 0.0;
#endif
        if (hit) g_loc = vec4(g_seg_colour, 1.0);
        g_loc_done = hit;
    }
#endif
#ifdef HAS_CONTOUR
    if (g_seg_mode == 3) {            // contour: opacity weighted by how edge-on the surface is
        vec3 n = eye_normal(object_normal(p, g_seg), view_eye);
        float edge = 1.0 - abs(dot(n, view_eye));
        float a = g_seg_alpha * edge * edge * edge;
        g_loc += (1.0 - g_loc.a) * vec4(c.rgb * a, a);
    }
#endif
}

void context_sample(vec3 p, float opacity, vec3 view_eye) {
    float v = intensity_at(p);
    vec4 tf = transfer(v);
    float a = tf.a * opacity;   // tf.a is already step-corrected
    if (a <= 0.0) return;
    vec3 col = tf.rgb;
#if defined(SHADING) && defined(MODE_BASELINE)
    col = phong(col, eye_normal(intensity_gradient(p), view_eye), view_eye);
#endif
    g_acc += (1.0 - g_acc.a) * vec4(col * a, a);
}

// ---- the ray ------------------------------------------------------------------------------------
struct Ray {
    vec3 o;         // origin in voxel coordinates (on the near plane)
    vec3 d;         // voxels per millimetre of ray
    vec3 inv_d;
    vec3 view_eye;  // eye-space direction from a sample towards the eye
};

// The ray through this pixel's centre: built in patient space from the inverse view-projection,
// carried into voxel space by the inverse affine.
Ray build_ray() {
    vec2 ndc = (gl_FragCoord.xy - u_viewport.xy) / u_viewport.zw * 2.0 - 1.0;
    vec4 a = u_inv_view_proj * vec4(ndc, -1.0, 1.0);
    vec4 b = u_inv_view_proj * vec4(ndc, 1.0, 1.0);
    vec3 start_w = a.xyz / a.w;
    vec3 dir_w = normalize(b.xyz / b.w - start_w);
    Ray r;
    r.view_eye = -normalize(u_world_to_eye * dir_w);
    r.o = (u_world_to_vox * vec4(start_w, 1.0)).xyz;
    vec3 d = mat3(u_world_to_vox) * dir_w;
    r.d = mix(d, vec3(1e-12), lessThan(abs(d), vec3(1e-12)));
    r.inv_d = 1.0 / r.d;
    return r;
}

// Clip the ray to the volume box ∩ crop box; the samples k_first..k_last (t = k · Δs) lie inside.
// False when the ray misses the box.
bool clip_ray(Ray r, out int k_first, out int k_last) {
    vec3 t0 = (u_box_lo - r.o) * r.inv_d, t1 = (u_box_hi - r.o) * r.inv_d;
    vec3 tmin = min(t0, t1), tmax = max(t0, t1);
    float t_near = max(max(tmin.x, tmin.y), max(tmin.z, 0.0));
    float t_far = min(min(tmax.x, tmax.y), tmax.z);
    k_first = int(ceil(t_near / u_step_mm));
    k_last = int(floor(t_far / u_step_mm));
    return t_near < t_far;
}

// ---- per-mode sample steps: each returns true when the ray may stop (early ray termination) -----
uint g_n_samples = 0u;   // samples evaluated
uint g_n_inside = 0u;    // of those, inside a visible object
uint g_n_skipped = 0u;   // samples jumped over by SKIP

// MODE_BASELINE: standard ray casting through the global transfer function.
bool baseline_step(vec3 p, vec3 view_eye) {
    context_sample(p, 1.0, view_eye);
    return g_acc.a >= u_ert;
}

// MODE_RGBA: the 8 corners' LUT colours interpolated (uniform_id != 0: the brick holds one ID).
bool rgba_step(vec3 p, uint uniform_id, vec3 view_eye) {
    vec4 c;
    if (uniform_id != 0u) c = lut_rgba(uniform_id); else c = sample_rgba(p);
    if (c.a > 0.0) {
        g_n_inside += 1u;
        float al = correct_alpha(c.a);
        // no segments here: the sample that adds most names the pick (its nearest voxel's ID)
        float w = (1.0 - g_acc.a) * al;
        if (w > g_pick_w) note_contribution(sample_nearest(p), w);
        vec3 col = c.rgb;   // the interpolated (straight) colour, as GL_LINEAR gives it
#ifdef SHADING
        col = phong(col, eye_normal(intensity_gradient(p), view_eye), view_eye);
#endif
        g_acc += (1.0 - g_acc.a) * vec4(col * al, al);
    }
#ifdef CONTEXT
    else context_sample(p, u_context_opacity, view_eye);
#endif
    return g_acc.a >= u_ert;
}

#if defined(SKIP) && !defined(MODE_NEAREST) && (defined(SHADING) || defined(HAS_CONTOUR))
// What the cell rules would have left in g_cell_* at p when all 8 corners hold `id` (a cell whose
// skip code says its footprint holds only `id`): membership_normal weighs the corners' normals
// by them, so the shortcut must not change the normal — the same expressions as cell_corners,
// no texture fetch.
void uniform_cell(vec3 p, uint id) {
    vec3 q = clamp(p, vec3(0.0), vec3(u_shape - 1));
    ivec3 a = ivec3(floor(q));
    vec3 t = q - vec3(a);
    vec4 wxy = vec4((1.0 - t.x) * (1.0 - t.y), t.x * (1.0 - t.y), (1.0 - t.x) * t.y, t.x * t.y);
    g_wlo = wxy * (1.0 - t.z);
    g_whi = wxy * t.z;
    g_cell_ok = true;
    g_cell_a = a;
    g_clo = uvec4(id); g_chi = uvec4(id);
}
#define UNIFORM_CELL(p, id) uniform_cell(p, id)
#else
#define UNIFORM_CELL(p, id)
#endif

// The ID at p by this build's sampling rule (uniform_id != 0: the skip cell holds one ID).
uint sample_id(vec3 p, uint uniform_id) {
    if (uniform_id != 0u) { UNIFORM_CELL(p, uniform_id); return uniform_id; }
    g_cell_ok = false;   // set by the cell rules when they read a cell at this sample
#if defined(MODE_NEAREST)
    return sample_nearest(p);
#elif defined(MODE_SNAP)
    return sample_snap(p);
#else
    return sample_membership(p);
#endif
}

// What a step tells the march: go on, stop (early ray termination), or an object was entered
// whose entry normal is still to be computed (SHADED_ENTRY: the march computes it after its inner
// loop, see march()).
const int STEP_ON = 0, STEP_STOP = 1, STEP_ENTERED = 2;

// A sample inside object `id` (or, for id 0, outside every object) after its segment is set up.
int inside_step(vec3 p, uint id, vec3 view_eye) {
    if (id != 0u) {
        g_n_inside += 1u;
        object_sample(p, view_eye);
        return g_acc.a + (1.0 - g_acc.a) * g_loc.a >= u_ert ? STEP_STOP : STEP_ON;
    }
#ifdef CONTEXT
    context_sample(p, u_context_opacity, view_eye);
    return g_acc.a >= u_ert ? STEP_STOP : STEP_ON;
#else
    return STEP_ON;
#endif
}

// MODE_NEAREST / SNAP / MEMBERSHIP: an ID first, then two-level compositing — a change of ID
// closes the open object segment and opens the next one.
int id_step(vec3 p, uint uniform_id, vec3 view_eye) {
    uint id = sample_id(p, uniform_id);
    if (id != g_seg) {
        end_segment();
        if (id != 0u) {
            begin_segment(id, p, view_eye);
#ifdef SHADED_ENTRY
            if (entry_needs_normal()) return STEP_ENTERED;
            g_seg_colour = phong(g_seg_rgba.rgb, g_seg_normal, view_eye);
#endif
        }
    }
    return inside_step(p, id, view_eye);
}

int sample_step(vec3 p, uint uniform_id, vec3 view_eye) {
#if defined(MODE_BASELINE)
    return baseline_step(p, view_eye) ? STEP_STOP : STEP_ON;
#elif defined(MODE_RGBA)
    return rgba_step(p, uniform_id, view_eye) ? STEP_STOP : STEP_ON;
#else
    return id_step(p, uniform_id, view_eye);
#endif
}

// ---- space skipping -------------------------------------------------------------------------
#ifdef SKIP
// The first sample past the exit of the box of grid units blo..bhi (each `size` voxels, `last`
// the grid's last unit per axis), counting the samples jumped over.  Boxes touching the grid's
// faces extend past them because clamp-to-edge maps those samples into the outer units.
int jump_out_of(Ray r, ivec3 blo, ivec3 bhi, int size, ivec3 last, int k, int k_last) {
    vec3 lo = mix(vec3(blo * size), vec3(-1e9), lessThanEqual(blo, ivec3(0)));
    vec3 hi = mix(vec3((bhi + 1) * size), vec3(1e9), greaterThanEqual(bhi, last));
    vec3 te = max((lo - r.o) * r.inv_d, (hi - r.o) * r.inv_d);
    float t_exit = min(min(te.x, te.y), te.z);
    // conservative by 1e-3 steps: a sample right at the exit is evaluated, never skipped
    int k_next = max(int(ceil(t_exit / u_step_mm - 1e-3)), k + 1);
    k_next = min(k_next, k_last + 1);
    g_n_skipped += uint(k_next - k);
    return k_next;
}

// The cell code at sample k (position p).  Code 0 (no in-focus ID in the cell's footprint), or
// a visible cell whose half-size sub-cell at p holds none: closes the open segment and returns
// the first k past the exit of the empty box (> k).  Otherwise returns k itself, sets
// g_need_focus and the cell's single ID in uniform_id (0 when it holds several).
int skip_empty_cells(Ray r, vec3 p, int k, int k_last, out uint uniform_id) {
    vec3 q = clamp(p, vec3(0.0), vec3(u_shape - 1));
    ivec3 bi = min(ivec3(floor(q / float(SKIP_CELL))), u_skip_grid - 1);
    uint code = texelFetch(u_bricks, bi, 0).r;
    uniform_id = 0u;
    if ((code & 1u) != 0u) {
#if SKIP_CELL > 1 && !defined(MODE_BASELINE)   // the baseline walks bricks, no sub-cell bits
        // bits 24..31: which of the cell's 8 half-size sub-cells hold an in-focus ID (their own
        // exact footprints), so rays pass a surface cell's empty half without sampling it
        ivec3 si = ivec3(floor(q / float(SKIP_CELL / 2)));
        ivec3 sb = si - 2 * bi;
        if (((code >> 24) & (1u << uint(sb.x + 2 * sb.y + 4 * sb.z))) == 0u) {
            end_segment();
            ivec3 last = ivec3(floor(vec3(u_shape - 1) / float(SKIP_CELL / 2)));
            return jump_out_of(r, si, si, SKIP_CELL / 2, last, k, k_last);
        }
#endif
        uniform_id = (code >> 2) & 0xFFFFu;
        g_need_focus = (code & 2u) != 0u;
        return k;
    }
    end_segment();
    // hierarchical skip: an invisible cell's code holds its chessboard distance d (in cells)
    // to the nearest visible cell, so the box of cells bi ± (d − 1) is empty: jump to its exit
    ivec3 reach = ivec3(max(int(code >> 2), 1) - 1);
    return jump_out_of(r, bi - reach, bi + reach, SKIP_CELL, u_skip_grid - 1, k, k_last);
}
#endif

// ---- march and write ------------------------------------------------------------------------
// Samples k_first..k_last of the ray, front to back, until early ray termination.  The entry
// normal of an object (SHADED_ENTRY) is computed outside the sampling loop: on a CPU rasteriser
// the lanes of a SIMD group reach their entries at different samples, and a normal computed in
// the loop would run (masked) once for every sample at which any lane enters — here the inner
// loop runs until every lane has entered an object or finished, then the group computes its
// normals once together, then goes on marching.
void march(Ray r, int k_first, int k_last) {
    int k = k_first;
    bool entered = true;
    while (entered) {
        entered = false;
        while (k <= k_last) {
            vec3 p = r.o + (float(k) * u_step_mm) * r.d;
            uint uniform_id = 0u;
#ifdef SKIP
            int k_next = skip_empty_cells(r, p, k, k_last, uniform_id);
            if (k_next != k) { k = k_next; continue; }
#endif
            g_n_samples += 1u;
            int s = sample_step(p, uniform_id, r.view_eye);
            if (s == STEP_STOP) { k = k_last + 1; break; }
            if (s == STEP_ENTERED) { entered = true; break; }
            k += 1;
        }
#ifdef SHADED_ENTRY
        if (entered) {
            vec3 p = r.o + (float(k) * u_step_mm) * r.d;
            shade_segment(p, r.view_eye);
            k = inside_step(p, g_seg, r.view_eye) == STEP_STOP ? k_last + 1 : k + 1;
        }
#endif
    }
    end_segment();
}

void write_outputs() {
#ifdef COST_VIEW
    f_color = vec4(heat(float(g_n_samples) / u_cost_scale), 1.0);
#else
    f_color = g_acc + (1.0 - g_acc.a) * vec4(u_background.rgb * u_background.a, u_background.a);
#endif
    f_info = uvec4(g_pick_id, g_n_samples, g_n_inside, g_n_skipped);
}

void main() {
    Ray ray = build_ray();
    int k_first, k_last;
    if (clip_ray(ray, k_first, k_last)) march(ray, k_first, k_last);
    write_outputs();
}
