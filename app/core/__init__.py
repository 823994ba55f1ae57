"""The Qt-free core of the application: the settings schema, the evented models, the
pipeline and its pure stages, the render service, auto quality, and the measurement
tab's Qt-free session. Nothing here imports Qt, PyVista, VTK or the command line."""
