#include "render/mesh.hpp"

#include <stdexcept>

#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

namespace keyhole::render {

Mesh load_mesh(const std::string& path) {
  auto fail = [&](const std::string& why) {
    return std::runtime_error("mesh '" + path + "': " + why);
  };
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

}  // namespace keyhole::render
