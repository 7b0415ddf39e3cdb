// VTU frames read back by VTK's own reader; the .pvd series valid after every frame.
#include <gtest/gtest.h>
#include <vtkDataArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkUnstructuredGrid.h>
#include <vtkXMLDataElement.h>
#include <vtkXMLDataParser.h>
#include <vtkXMLUnstructuredGridReader.h>

#include "engine/output.hpp"
#include "test_support.hpp"

namespace upm::test {
namespace {

template <int D>
std::unique_ptr<ParticleSet<D>> make_set(std::size_t n, double t) {
  auto s = std::make_unique<ParticleSet<D>>("fluid", SetKind::Fluid);
  auto& pressure = s->template add<double>("pressure", true);
  s->template add<double>("scratch", false);  // not an output field
  s->resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    for (int d = 0; d < D; ++d) {
      s->position()[i][d] = 0.1 * i + d + t;
      s->velocity()[i][d] = -0.5 * i + 2 * d;
    }
    s->mass()[i] = 1.0 + i;
    s->density()[i] = 1000.0 + i;
    pressure[i] = 9.81 * i;
    s->id()[i] = static_cast<Id>(100 + i);
  }
  return s;
}

vtkSmartPointer<vtkUnstructuredGrid> read_vtu(const std::string& path) {
  vtkNew<vtkXMLUnstructuredGridReader> reader;
  reader->SetFileName(path.c_str());
  reader->Update();
  return vtkSmartPointer<vtkUnstructuredGrid>(reader->GetOutput());
}

template <int D>
void check_round_trip() {
  TempDir dir;
  auto set = make_set<D>(57, 0.0);
  const std::string path = dir.str("frame.vtu");
  write_vtu(snapshot<D>(*set, 0.0), path);
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  auto grid = read_vtu(path);
  ASSERT_EQ(grid->GetNumberOfPoints(), 57);
  EXPECT_EQ(grid->GetNumberOfCells(), 57);  // one vertex cell per particle
  auto* pd = grid->GetPointData();
  ASSERT_NE(pd->GetArray("velocity"), nullptr);
  ASSERT_NE(pd->GetArray("pressure"), nullptr);
  ASSERT_NE(pd->GetArray("density"), nullptr);
  ASSERT_NE(pd->GetArray("mass"), nullptr);
  ASSERT_NE(pd->GetArray("id"), nullptr);
  EXPECT_EQ(pd->GetArray("scratch"), nullptr);
  EXPECT_EQ(pd->GetArray("velocity")->GetNumberOfComponents(), 3);
  const auto& pressure = set->template get<double>("pressure");
  for (vtkIdType i = 0; i < 57; ++i) {
    double p[3];
    grid->GetPoint(i, p);
    for (int d = 0; d < 3; ++d) {
      EXPECT_EQ(p[d], d < D ? set->position()[i][d] : 0.0);
      EXPECT_EQ(pd->GetArray("velocity")->GetComponent(i, d), d < D ? set->velocity()[i][d] : 0.0);
    }
    EXPECT_EQ(pd->GetArray("pressure")->GetComponent(i, 0), pressure[i]);
    EXPECT_EQ(pd->GetArray("density")->GetComponent(i, 0), set->density()[i]);
    EXPECT_EQ(pd->GetArray("id")->GetComponent(i, 0), static_cast<double>(set->id()[i]));
  }
}

TEST(Output, VtuReadsBackEqual2D) {
  check_round_trip<2>();
}
TEST(Output, VtuReadsBackEqual3D) {
  check_round_trip<3>();
}

// Parses a .pvd with VTK's XML parser; returns (time, file) of every DataSet.
std::vector<std::pair<double, std::string>> parse_pvd(const std::string& path) {
  vtkNew<vtkXMLDataParser> parser;
  parser->SetFileName(path.c_str());
  EXPECT_EQ(parser->Parse(), 1) << path;
  vtkXMLDataElement* root = parser->GetRootElement();
  std::vector<std::pair<double, std::string>> out;
  if (!root) return out;
  EXPECT_STREQ(root->GetName(), "VTKFile");
  EXPECT_STREQ(root->GetAttribute("type"), "Collection");
  vtkXMLDataElement* coll = root->GetNestedElement(0);
  EXPECT_STREQ(coll->GetName(), "Collection");
  for (int k = 0; k < coll->GetNumberOfNestedElements(); ++k) {
    vtkXMLDataElement* ds = coll->GetNestedElement(k);
    EXPECT_STREQ(ds->GetName(), "DataSet");
    out.emplace_back(std::stod(ds->GetAttribute("timestep")), ds->GetAttribute("file"));
  }
  return out;
}

TEST(Output, PvdIsValidAfterEveryFrame) {
  TempDir dir;
  SeriesWriter series(dir.str(), {"fluid", "walls"});
  for (int frame = 0; frame < 6; ++frame) {
    const double t = 0.125 * frame;
    auto fluid = make_set<2>(10 + frame, t);
    auto walls = make_set<2>(4, 0.0);
    series.write({snapshot<2>(*fluid, t), snapshot<2>(*walls, t)}, frame);
    for (const std::string set : {"fluid", "walls"}) {
      const auto entries = parse_pvd(dir.str(set + ".pvd"));
      ASSERT_EQ(entries.size(), static_cast<std::size_t>(frame + 1));
      for (int k = 0; k <= frame; ++k) {
        EXPECT_DOUBLE_EQ(entries[k].first, 0.125 * k);
        auto grid = read_vtu(dir.str(entries[k].second));
        EXPECT_EQ(grid->GetNumberOfPoints(), set == "fluid" ? 10 + k : 4);
      }
    }
    EXPECT_FALSE(fs::exists(dir.str("fluid.pvd.tmp")));
  }
}

TEST(Output, UnwritableFrameIsAnIoError) {
  TempDir dir;
  auto set = make_set<2>(3, 0.0);
  EXPECT_THROW(write_vtu(snapshot<2>(*set, 0.0), dir.str("missing/dir/frame.vtu")), IoError);
}

TEST(Output, BackgroundWriterRethrowsJobErrors) {
  BackgroundWriter w;
  int done = 0;
  w.submit([&] { ++done; });
  w.submit([] { throw IoError("x.vtu", "disk full"); });
  EXPECT_THROW(w.finish(), IoError);
  w.submit([&] { ++done; });
  w.finish();
  EXPECT_EQ(done, 2);
}

}  // namespace
}  // namespace upm::test
