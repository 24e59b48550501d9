// Triangle meshes from files (OBJ, STL, ... anything assimp reads), flattened into
// one vertex/index list in the file's own coordinates (m).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace keyhole::render {

struct Mesh {
  std::vector<float> positions;       // x y z per vertex, m
  std::vector<float> normals;         // unit, one per vertex
  std::vector<std::uint32_t> indices; // three per triangle
  std::size_t vertex_count() const { return positions.size() / 3; }
  std::size_t triangle_count() const { return indices.size() / 3; }
};

// Loads every mesh of the file with its node transforms applied, smooth normals
// generated where the file has none. Throws std::runtime_error naming the path and
// assimp's message for a missing, unreadable or corrupt file, or one with no
// triangles, and at once for anything but a regular file of at most kMaxMeshBytes.
inline constexpr long long kMaxMeshBytes = 256LL << 20;
Mesh load_mesh(const std::string& path);

// Meshes loaded once per path for whoever keeps it (a run's snapshots, a console
// session), rather than read again for every frame. get() throws as load_mesh does
// (a failed path is not kept).
class MeshCache {
 public:
  const Mesh& get(const std::string& path);

 private:
  std::map<std::string, Mesh> meshes_;
};

}  // namespace keyhole::render
