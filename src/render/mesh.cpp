#include "render/mesh.hpp"

#include <sys/stat.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

namespace keyhole::render {

Mesh load_mesh(const std::string& path) {
  auto fail = [&](const std::string& why) {
    return std::runtime_error("mesh '" + path + "': " + why);
  };
  // what a path names is looked at before assimp opens it: a FIFO would block the
  // open, and a huge (or sparse) file would be read whole before it is refused
  struct stat st;
  if (stat(path.c_str(), &st) != 0) throw fail(std::string("cannot load (") + std::strerror(errno) + ")");
  if (!S_ISREG(st.st_mode)) throw fail("cannot load (not a regular file)");
  if (st.st_size > kMaxMeshBytes)
    throw fail("cannot load (" + std::to_string(st.st_size) + " bytes, more than the " +
               std::to_string(kMaxMeshBytes >> 20) + " MiB a mesh may have)");
  // one Importer per call: assimp's importers keep state and are not shared
  Assimp::Importer importer;
  // no lines or points: only triangles reach the renderer
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const aiScene* scene = importer.ReadFile(
      path, aiProcess_Triangulate | aiProcess_GenSmoothNormals | aiProcess_JoinIdenticalVertices |
                aiProcess_PreTransformVertices | aiProcess_SortByPType |
                aiProcess_ValidateDataStructure);
  if (!scene) {
    const std::string msg = importer.GetErrorString();
    throw fail("cannot load (" + (msg.empty() ? std::string("unknown assimp error") : msg) + ")");
  }
  if ((scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE) != 0) throw fail("incomplete scene (corrupt file?)");

  Mesh out;
  for (unsigned mi = 0; mi < scene->mNumMeshes; ++mi) {
    const aiMesh* m = scene->mMeshes[mi];
    if (!m || !m->HasPositions() || !m->HasFaces()) continue;
    const auto base = static_cast<std::uint32_t>(out.vertex_count());
    for (unsigned v = 0; v < m->mNumVertices; ++v) {
      const aiVector3D& p = m->mVertices[v];
      out.positions.insert(out.positions.end(), {p.x, p.y, p.z});
      const aiVector3D n = m->HasNormals() ? m->mNormals[v] : aiVector3D(0, 0, 1);
      out.normals.insert(out.normals.end(), {n.x, n.y, n.z});
    }
    for (unsigned f = 0; f < m->mNumFaces; ++f) {
      const aiFace& face = m->mFaces[f];
      if (face.mNumIndices != 3) continue;
      for (unsigned k = 0; k < 3; ++k) {
        if (face.mIndices[k] >= m->mNumVertices) throw fail("face index out of range");
        out.indices.push_back(base + face.mIndices[k]);
      }
    }
  }
  if (out.indices.empty()) throw fail("no triangles in the file");
  return out;
}

const Mesh& MeshCache::get(const std::string& path) {
  if (const auto it = meshes_.find(path); it != meshes_.end()) return it->second;
  return meshes_.emplace(path, load_mesh(path)).first->second;
}

}  // namespace keyhole::render
