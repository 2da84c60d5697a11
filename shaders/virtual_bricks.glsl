// virtual_bricks.glsl — reading the volume through a brick cache (virtual texturing), VIRTUAL_BRICKS.
//
// Technique (neuroglancer, BigVolumeViewer, Gigavoxels): the GPU holds an atlas per channel — the
// u_ids, u_normals and u_intensity samplers are then atlases of fixed slot count — filled with
// bricks of BRICK = 2^LOG2_BRICK voxels from any pyramid level, each stored with a 1-texel apron
// (its neighbours' voxels, edges repeated at the volume's faces).  u_page holds one texel per
// level-0 brick: (offset, level) of the finest resident level covering that brick
// (app/renderer/brick_cache.py PageTable).  Level-0 voxel c lives at level-L voxel c >> L of a
// ceil-halving pyramid, and at atlas texel (c >> L) + offset.  Where the fine brick is not resident
// the entry names a coarser one: those samples read the coarser level, whose IDs are all present
// in the labels (the label pyramid keeps labels, it never averages them).  Entries with nothing
// resident point into slot 0, which is all zero (level 31: c >> 31 = 0).
//
// Integer fetches (IDs, normals) translate each voxel on its own, so with every brick resident at
// level 0 they read exactly the texels of the whole-volume textures: the picture is the same.  They
// never read a brick's apron (a voxel's own page entry maps it inside its brick), so the normals
// are stored 0 there (app/renderer/zoom_cache.py computes them only inside the brick).
// Trilinear intensity picks the brick of p's nearest voxel; its 8-texel footprint at that level
// stays inside the brick and its apron, so the hardware filter never reads a neighbour slot.

uniform isampler3D u_page;   // per level-0 brick: xyz offset, w level (RGBA32I)

ivec4 vb_entry(ivec3 c) {
    return texelFetch(u_page, c >> LOG2_BRICK, 0);
}

// The atlas texel of level-0 voxel c (0 <= c < u_shape).
ivec3 vb_texel(ivec3 c) {
    ivec4 e = vb_entry(c);
    return (c >> e.w) + e.xyz;
}

// The normalised atlas coordinate for a trilinear read at continuous level-0 position p.
vec3 vb_coord(vec3 p, ivec3 shape, vec3 atlas_size) {
    vec3 q = clamp(p, vec3(0.0), vec3(shape - 1));
    ivec4 e = vb_entry(ivec3(floor(q + 0.5)));
    vec3 ql = (q + 0.5) * exp2(-float(e.w)) - 0.5;    // level-L voxel coordinates
    return (ql + vec3(e.xyz) + 0.5) / atlas_size;
}
