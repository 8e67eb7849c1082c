#version 330 core
// An occlusion query's hull writes nothing (the colour and depth masks are off): only
// whether any of its samples passes the depth test counts (occlusion.py).
void main() {}
