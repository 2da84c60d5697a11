"""The viewer: the glfw window and the headless host around one frame sequence, the ImGui panel
and its tabs, the actions that turn widget changes into state changes, the background
segmentation job."""
