// Scene loading with the renderer's mesh checks and Gmsh's tissue meshes: kept out of the scene library so
// that it (and the parser fuzzer) links without render/.
#include "io/scene_file.hpp"

#include "meshing/gmsh_mesh.hpp"
#include "orifice/orifice.hpp"
#include "render/assets.hpp"
#include "render/mesh.hpp"

namespace keyhole {
namespace {

class RenderMeshes : public MeshCheck {
 public:
  std::string builtin_link(int link) const override { return render::builtin_link_mesh(link); }
  std::string builtin_instrument() const override { return render::builtin_instrument_mesh(); }
  std::string builtin_orifice(OrificeType type) const override {
    return render::builtin_orifice_mesh(orifice::kind_of(type).body_mesh(type));
  }
  void load(const std::string& file) const override { (void)render::load_mesh(file); }
  std::shared_ptr<const TissueMesh> tissue(const std::string& file) const override {
    return std::make_shared<const TissueMesh>(meshing::read_tissue(file));
  }
  Eigen::AlignedBox3d bounds(const std::string& file) const override {
    const render::Mesh m = render::load_mesh(file);
    Eigen::AlignedBox3d b;
    for (std::size_t i = 0; i < m.vertex_count(); ++i)
      b.extend(Vec3(m.positions[3 * i], m.positions[3 * i + 1], m.positions[3 * i + 2]));
    return b;
  }
};

}  // namespace

std::string resolved_yaml_render(const Scene& scene) {
  const RenderMeshes meshes;
  return resolved_yaml(scene, &meshes);
}

Scene parse_scene(const std::string& text, const std::string& file,
                  const std::vector<std::string>& overrides) {
  const RenderMeshes meshes;
  return parse_scene(text, file, overrides, &meshes);
}

Scene load_scene(const std::string& path, const std::vector<std::string>& overrides) {
  return parse_scene(read_scene_file(path), path, overrides);
}

}  // namespace keyhole
