// Placeholder so CMake configures shark::render until the renderer lands.
namespace shark::render {}
