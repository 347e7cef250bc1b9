// The default view against scenes whose right view is known: the official Cornell box (open
// towards -z: seen from -z), the same box mirrored in z as in Morgan McGuire's
// CornellBox-Original.obj (open towards +z: seen from +z), a closed room (seen from inside)
// and a closed object (seen from -z).
#include "core/scene/default_view.h"

#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "core/scene/job_spec.h"
#include "core/scene/scene_loader.h"

namespace rad {
namespace {

std::string TempPath(const std::string& name) {
  return (std::string(::testing::TempDir()) + "/default_view_" + name);
}

// The Cornell box OBJ with z negated and every face's winding reversed (front faces stay
// front faces): its opening then faces +z.
Scene MirroredCornell() {
  std::ifstream in(std::string(RAD_SOURCE_DIR) + "/scenes/cornell_box/cornell_box.obj");
  std::ostringstream out;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string tag;
    ls >> tag;
    if (tag == "v") {
      double x, y, z;
      ls >> x >> y >> z;
      out << "v " << x << " " << y << " " << -z << "\n";
    } else if (tag == "f") {
      std::vector<std::string> idx;
      for (std::string s; ls >> s;) idx.push_back(s);
      out << "f";
      for (auto it = idx.rbegin(); it != idx.rend(); ++it) out << " " << *it;
      out << "\n";
    } else if (tag == "mtllib" || tag == "usemtl") {
      out << "\n";  // materials do not matter here
    } else {
      out << line << "\n";
    }
  }
  const std::string path = TempPath("mirrored.obj");
  std::ofstream(path) << out.str();
  auto s = LoadScene(path);
  EXPECT_TRUE(s.ok()) << s.status();
  return *std::move(s);
}

// A unit cube; faces towards the inside (a room) or the outside (an object).
Scene Cube(bool inward) {
  std::ostringstream o;
  for (int i = 0; i < 8; ++i)
    o << "v " << (i & 1) << " " << (i >> 1 & 1) << " " << (i >> 2 & 1) << "\n";
  // Outward-facing quads (counter-clockwise seen from outside), 1-based.
  const int q[6][4] = {{1, 3, 4, 2}, {5, 6, 8, 7}, {1, 2, 6, 5},
                       {3, 7, 8, 4}, {1, 5, 7, 3}, {2, 4, 8, 6}};
  for (const auto& f : q) {
    if (inward)
      o << "f " << f[3] << " " << f[2] << " " << f[1] << " " << f[0] << "\n";
    else
      o << "f " << f[0] << " " << f[1] << " " << f[2] << " " << f[3] << "\n";
  }
  const std::string path = TempPath(inward ? "room.obj" : "object.obj");
  std::ofstream(path) << o.str();
  auto s = LoadScene(path);
  EXPECT_TRUE(s.ok()) << s.status();
  return *std::move(s);
}

TEST(DefaultView, SeesTheCornellBoxThroughItsOpeningEitherWayRound) {
  auto official = LoadScene(std::string(RAD_SOURCE_DIR) + "/scenes/cornell_box/cornell_box.obj");
  ASSERT_TRUE(official.ok()) << official.status();
  const DefaultView a = ChooseDefaultView(*official);
  EXPECT_EQ(a.direction, dvec3(0, 0, 1));
  EXPECT_FALSE(a.inside);
  const Scene mirrored = MirroredCornell();
  const DefaultView b = ChooseDefaultView(mirrored);
  EXPECT_EQ(b.direction, dvec3(0, 0, -1));
  EXPECT_FALSE(b.inside);
  // Resolved: the camera stands on the open side, outside the box, looking at its centre.
  auto s = ResolveJobSpec(radiosity::v1::JobSpec(), mirrored.bounds, {}, &mirrored);
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_GT(s->camera.position.z, mirrored.bounds.hi.z);
  EXPECT_EQ(s->camera.look_at, dvec3(mirrored.bounds.Center()));
  auto o = ResolveJobSpec(radiosity::v1::JobSpec(), official->bounds, {}, &*official);
  ASSERT_TRUE(o.ok());
  EXPECT_LT(o->camera.position.z, official->bounds.lo.z);
}

TEST(DefaultView, AClosedRoomIsSeenFromInsideAClosedObjectFromMinusZ) {
  const Scene room = Cube(true), object = Cube(false);
  const DefaultView r = ChooseDefaultView(room);
  EXPECT_TRUE(r.inside);
  auto s = ResolveJobSpec(radiosity::v1::JobSpec(), room.bounds, {}, &room);
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(s->camera.position, dvec3(0.5, 0.5, 0.5));
  const DefaultView b = ChooseDefaultView(object);
  EXPECT_FALSE(b.inside);
  EXPECT_EQ(b.direction, dvec3(0, 0, 1));
}

}  // namespace
}  // namespace rad
