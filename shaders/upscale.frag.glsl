// upscale.frag.glsl — copy the raymarched picture into the caller's framebuffer.
//
// The raymarch pass renders into an offscreen target (so picking has its integer attachment and
// resolution_scale < 1 can raymarch fewer pixels while the user drags); this pass stretches that
// picture over the caller's viewport with bilinear filtering.  At scale 1 it is an exact copy
// (texel centres land on pixel centres).
#version 330 core

uniform sampler2D u_image;
in vec2 v_uv;
out vec4 f_color;

void main() {
    f_color = texture(u_image, v_uv);
}
