// fullscreen.vert.glsl — one triangle that covers the viewport.
//
// No vertex buffer: gl_VertexID 0, 1, 2 give clip positions (-1,-1), (3,-1), (-1,3); the part
// outside [-1, 1]² is clipped away, so every pixel runs the fragment shader exactly once (a quad
// of two triangles would shade the diagonal twice on some drivers).  v_uv is the [0, 1]² position.
#version 330 core

out vec2 v_uv;

void main() {
    vec2 pos = vec2(float((gl_VertexID & 1) << 2) - 1.0, float((gl_VertexID & 2) << 1) - 1.0);
    v_uv = pos * 0.5 + 0.5;
    gl_Position = vec4(pos, 0.0, 1.0);
}
