// Per-frame data, one uniform buffer shared by every program (binding FRAME_BINDING).
layout(std140) uniform FrameBlock {
    mat4 u_clip_from_world;
    mat4 u_view_from_world;
    vec4 u_camera_pos_ws;  // xyz: camera position, metres
};
