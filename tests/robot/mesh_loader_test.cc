#include "robot/mesh_loader.h"

#include <cstdlib>

#include <gtest/gtest.h>

#include "robot/errors.h"
#include "tests/robot/meshes.h"
#include "tests/test_utils.h"

namespace vigil::robot {
namespace {

using testing::TempDir;

class MeshFormatTest : public ::testing::TestWithParam<std::string> {};

// Each format gives the same 4 triangles; scale and origin are applied.
TEST_P(MeshFormatTest, LoadsTetrahedronScaledAndPlaced) {
  const TempDir dir;
  const std::string ext = GetParam();
  const std::string text = ext == "stl"   ? testing::TetrahedronStl()
                           : ext == "obj" ? testing::TetrahedronObj()
                                          : testing::TetrahedronDae();
  const auto file = dir.Write("tet." + ext, text);
  Eigen::Isometry3d X_LG = Eigen::Isometry3d::Identity();
  X_LG.translation() << 1, 2, 3;
  const CollisionMesh mesh = LoadCollisionMesh(file, Eigen::Vector3d(2, 3, 4), X_LG);
  EXPECT_EQ(mesh.triangles.cols(), 4);
  ASSERT_GE(mesh.vertices_L.cols(), 4);
  const Eigen::Vector3f lo = mesh.vertices_L.rowwise().minCoeff();
  const Eigen::Vector3f hi = mesh.vertices_L.rowwise().maxCoeff();
  EXPECT_LT((lo - Eigen::Vector3f(1, 2, 3)).norm(), 1e-6) << lo.transpose();
  EXPECT_LT((hi - Eigen::Vector3f(3, 5, 7)).norm(), 1e-6) << hi.transpose();
  for (int t = 0; t < mesh.triangles.cols(); ++t) {
    for (int k = 0; k < 3; ++k) EXPECT_LT(mesh.triangles(k, t), mesh.vertices_L.cols());
  }
}

INSTANTIATE_TEST_SUITE_P(Formats, MeshFormatTest, ::testing::Values("stl", "obj", "dae"));

TEST(LoadCollisionMeshTest, GarbageFileIsAnInputErrorNamingTheFile) {
  const TempDir dir;
  const auto file = dir.Write("broken.stl", "this is not a mesh\n");
  VIGIL_EXPECT_THROWS_MESSAGE(
      LoadCollisionMesh(file, Eigen::Vector3d::Ones(), Eigen::Isometry3d::Identity()),
      InputError, "broken.stl", "cannot load mesh");
}

TEST(ResolveResourcePathTest, RelativeAbsoluteAndFileUris) {
  const TempDir dir;
  const auto file = dir.Write("meshes/a.stl", testing::TetrahedronStl());
  EXPECT_EQ(ResolveResourcePath("meshes/a.stl", dir.path(), {}, "here"), file);
  EXPECT_EQ(ResolveResourcePath(file.string(), "/nonexistent", {}, "here"), file);
  EXPECT_EQ(ResolveResourcePath("file://" + file.string(), "/nonexistent", {}, "here"), file);
  VIGIL_EXPECT_THROWS_MESSAGE(ResolveResourcePath("meshes/b.stl", dir.path(), {}, "link 'x'"),
                              InputError, "link 'x'", "b.stl", "does not exist");
}

TEST(ResolveResourcePathTest, PackageUrisFromMapRosPathOrAncestorFolder) {
  const TempDir dir;
  const auto file = dir.Write("ws/my_robot/meshes/a.stl", testing::TetrahedronStl());
  // An explicit map wins.
  EXPECT_EQ(ResolveResourcePath("package://pkg/meshes/a.stl", "/nonexistent",
                                {{"pkg", dir / "ws/my_robot"}}, "here"),
            file);
  // An ancestor of the URDF's folder with the package's name.
  EXPECT_EQ(ResolveResourcePath("package://my_robot/meshes/a.stl",
                                dir / "ws/my_robot/urdf", {}, "here"),
            file);
  // $ROS_PACKAGE_PATH.
  ::setenv("ROS_PACKAGE_PATH", (dir / "ws").c_str(), 1);
  EXPECT_EQ(ResolveResourcePath("package://my_robot/meshes/a.stl", "/nonexistent", {}, "here"),
            file);
  ::unsetenv("ROS_PACKAGE_PATH");
  VIGIL_EXPECT_THROWS_MESSAGE(
      ResolveResourcePath("package://other/meshes/a.stl", dir.path(), {}, "link 'x'"),
      InputError, "link 'x'", "package 'other' not found");
}

}  // namespace
}  // namespace vigil::robot
