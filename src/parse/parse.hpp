// The scene parser's interface (keyhole_scene, with yaml-cpp inside): YAML text to a
// validated Scene and back. load_scene, with the renderer's mesh checks, is in
// io/scene_file.hpp; scene.hpp is the plain data the physics needs.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "scene/scene.hpp"

namespace keyhole {

// How validation finds and checks render meshes; load_scene and parse_scene use the
// renderer's. Kept abstract so the scene library needs no renderer.
class MeshCheck {
 public:
  virtual ~MeshCheck() = default;
  virtual std::string builtin_link(int link) const = 0;  // 1..6
  virtual std::string builtin_instrument() const = 0;
  virtual std::string builtin_orifice(OrificeType type) const = 0;  // "" for none
  virtual void load(const std::string& file) const = 0;  // throws std::exception why not
  // a tissue's tetrahedral mesh (a kind's tet_mesh key: Gmsh's .msh), read and checked
  // (throws std::exception why not: an inverted tetrahedron, a volume in no group);
  // null: this checker reads none
  virtual std::shared_ptr<const TissueMesh> tissue(const std::string& file) const {
    (void)file;
    return nullptr;
  }
  // the mesh's bounding box in its own coordinates (m); empty when unknown
  virtual Eigen::AlignedBox3d bounds(const std::string& file) const {
    (void)file;
    return {};
  }
};

// Overrides (`PATH=VALUE` strings, applied before validation) and validation of a
// scene's text (`file` names it in messages), with the mesh checks given; nullptr
// skips them (the scene's mesh paths stay as written, built-in ones unset): for the
// fuzzer and parse-only tools. Throws SceneError with every problem found.
Scene parse_scene(const std::string& text, const std::string& file,
                  const std::vector<std::string>& overrides, const MeshCheck* meshes);

// The whole scene as YAML (scene.resolved.yaml): every key, defaults included, the
// name explicit, the scene's own mesh paths absolute (those equal to `builtins`' are
// left out, so they stay built-in). Reading it back gives the same Scene: the same
// values, the same trials (a campaign's generated again from the seed).
std::string resolved_yaml(const Scene& scene, const MeshCheck* builtins = nullptr);

// The rows of docs/scene-reference.md that the estimators' tables make (the type and
// each kind's keys, with the kinds that read each), as the page writes them; a test
// holds the page to them, so a new kind's keys cannot go undocumented.
std::vector<std::string> estimator_reference_rows();
// The orifice's rows of docs/scene-reference.md, from its kinds' tables (orifice/<kind>.cpp).
std::vector<std::string> orifice_reference_rows();
// The target's rows, from its kinds' tables (target/<kind>.cpp).
std::vector<std::string> target_reference_rows();
// docs/scene-reference.md's sensors.* rows, from the roles and the sensor kinds' tables
std::vector<std::string> sensor_reference_rows();

}  // namespace keyhole
