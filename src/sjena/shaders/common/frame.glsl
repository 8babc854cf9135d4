// Per-frame data, one uniform buffer shared by every program (binding FRAME_BINDING).
layout(std140) uniform FrameBlock {
    mat4 u_clip_from_world;
    mat4 u_view_from_world;
    vec4 u_camera_pos_ws;  // xyz: camera position, metres
    vec4 u_view_dir_ws;    // xyz: unit direction toward the camera, along its axis; w: 1 for an
                           // orthographic camera (its rays are parallel), 0 for a perspective one
};

// Unit direction from a surface point toward the viewer: toward the eye for a perspective
// camera; for an orthographic one the same for every point, back along the view axis.
vec3 view_dir_ws(vec3 position_ws) {
    return u_view_dir_ws.w > 0.5 ? u_view_dir_ws.xyz
                                 : normalize(u_camera_pos_ws.xyz - position_ws);
}
