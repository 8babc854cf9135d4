#version 330 core
// Depth is written by the rasteriser; nothing to compute.
void main() {}
