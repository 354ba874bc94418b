// Every third-party library of occplan is found, links and does one real thing. Later modules
// (model, planner, readers) stand on these; a broken install shows up here first, by name.
#include <gtest/gtest.h>
#include <torch/torch.h>
#include <yaml-cpp/yaml.h>

#include <IpIpoptApplication.hpp>
#include <IpTNLP.hpp>
#include <cairo.h>
#include <fcl/fcl.h>
#include <google/protobuf/stubs/common.h>
#include <nlopt.hpp>
#include <ompl/base/spaces/SE2StateSpace.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <pugixml.hpp>
#include <spdlog/spdlog.h>

#include <Eigen/Dense>
#include <fstream>
#include <string>

namespace {

TEST(DependenciesTest, EigenSolvesALinearSystem) {
  Eigen::Matrix2d a;
  a << 2, 1, 1, 3;
  const Eigen::Vector2d x = a.colPivHouseholderQr().solve(Eigen::Vector2d(3, 5));
  EXPECT_NEAR(x(0), 0.8, 1e-12);
  EXPECT_NEAR(x(1), 1.4, 1e-12);
}

TEST(DependenciesTest, FclFindsBoxContact) {
  auto box = std::make_shared<fcl::Boxd>(2.0, 2.0, 2.0);
  fcl::CollisionObjectd a(box), b(box);
  b.setTranslation(fcl::Vector3d(1.5, 0, 0));
  fcl::CollisionRequestd request;
  fcl::CollisionResultd result;
  fcl::collide(&a, &b, request, result);
  EXPECT_TRUE(result.isCollision());
  b.setTranslation(fcl::Vector3d(2.5, 0, 0));
  fcl::CollisionResultd apart;
  fcl::collide(&a, &b, request, apart);
  EXPECT_FALSE(apart.isCollision());
}

TEST(DependenciesTest, OmplPlansInAnEmptyPlane) {
  namespace ob = ompl::base;
  namespace og = ompl::geometric;
  auto space = std::make_shared<ob::SE2StateSpace>();
  ob::RealVectorBounds bounds(2);
  bounds.setLow(-10);
  bounds.setHigh(10);
  space->setBounds(bounds);
  og::SimpleSetup setup(space);
  setup.setStateValidityChecker([](const ob::State*) { return true; });
  ob::ScopedState<ob::SE2StateSpace> start(space), goal(space);
  start->setXY(-5, -5);
  goal->setXY(5, 5);
  setup.setStartAndGoalStates(start, goal);
  setup.setPlanner(std::make_shared<og::RRTConnect>(setup.getSpaceInformation()));
  ompl::msg::setLogLevel(ompl::msg::LOG_WARN);
  EXPECT_EQ(setup.solve(1.0), ob::PlannerStatus::EXACT_SOLUTION);
}

// min (x - 2)^2 subject to nothing: one variable, exact Hessian.
class QuadraticNlp : public Ipopt::TNLP {
 public:
  double solution = 0.0;
  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac, Ipopt::Index& nnz_h,
                    IndexStyleEnum& style) override {
    n = 1, m = 0, nnz_jac = 0, nnz_h = 1, style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Ipopt::Index, Ipopt::Number* xl, Ipopt::Number* xu, Ipopt::Index,
                       Ipopt::Number*, Ipopt::Number*) override {
    xl[0] = -1e19, xu[0] = 1e19;
    return true;
  }
  bool get_starting_point(Ipopt::Index, bool, Ipopt::Number* x, bool, Ipopt::Number*,
                          Ipopt::Number*, Ipopt::Index, bool, Ipopt::Number*) override {
    x[0] = -3.0;
    return true;
  }
  bool eval_f(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number& f) override {
    f = (x[0] - 2) * (x[0] - 2);
    return true;
  }
  bool eval_grad_f(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number* g) override {
    g[0] = 2 * (x[0] - 2);
    return true;
  }
  bool eval_g(Ipopt::Index, const Ipopt::Number*, bool, Ipopt::Index, Ipopt::Number*) override {
    return true;
  }
  bool eval_jac_g(Ipopt::Index, const Ipopt::Number*, bool, Ipopt::Index, Ipopt::Index,
                  Ipopt::Index*, Ipopt::Index*, Ipopt::Number*) override {
    return true;
  }
  bool eval_h(Ipopt::Index, const Ipopt::Number*, bool, Ipopt::Number obj_factor, Ipopt::Index,
              const Ipopt::Number*, bool, Ipopt::Index, Ipopt::Index* rows, Ipopt::Index* cols,
              Ipopt::Number* values) override {
    if (values == nullptr) {
      rows[0] = 0, cols[0] = 0;
    } else {
      values[0] = 2 * obj_factor;
    }
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn, Ipopt::Index, const Ipopt::Number* x,
                         const Ipopt::Number*, const Ipopt::Number*, Ipopt::Index,
                         const Ipopt::Number*, const Ipopt::Number*, Ipopt::Number,
                         const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    solution = x[0];
  }
};

TEST(DependenciesTest, IpoptSolvesAQuadratic) {
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  app->Options()->SetIntegerValue("print_level", 0);
  app->Options()->SetStringValue("sb", "yes");
  ASSERT_EQ(app->Initialize(), Ipopt::Solve_Succeeded);
  Ipopt::SmartPtr<QuadraticNlp> nlp = new QuadraticNlp();
  EXPECT_EQ(app->OptimizeTNLP(Ipopt::SmartPtr<Ipopt::TNLP>(GetRawPtr(nlp))),
            Ipopt::Solve_Succeeded);
  EXPECT_NEAR(nlp->solution, 2.0, 1e-6);
}

TEST(DependenciesTest, NloptMinimisesAQuadratic) {
  nlopt::opt opt(nlopt::LD_LBFGS, 2);
  opt.set_min_objective(
      [](const std::vector<double>& x, std::vector<double>& grad, void*) {
        if (!grad.empty()) grad = {2 * (x[0] - 1), 2 * (x[1] + 3)};
        return (x[0] - 1) * (x[0] - 1) + (x[1] + 3) * (x[1] + 3);
      },
      nullptr);
  opt.set_xtol_rel(1e-10);
  std::vector<double> x = {0, 0};
  double value = 0;
  opt.optimize(x, value);
  EXPECT_NEAR(x[0], 1.0, 1e-6);
  EXPECT_NEAR(x[1], -3.0, 1e-6);
}

// Debian's LibTorch calls the system libblas.so.3; it must be OpenBLAS, not the reference BLAS
// (3-8x slower, see docs/dependencies.md).
TEST(DependenciesTest, TorchMultipliesOnOpenBlas) {
  torch::manual_seed(1);
  const torch::Tensor a = torch::randn({64, 64});
  const torch::Tensor b = torch::eye(64);
  EXPECT_TRUE(torch::allclose(torch::mm(a, b), a));
  std::ifstream maps("/proc/self/maps");
  std::string line, blas;
  while (std::getline(maps, line)) {
    if (line.find("libblas") != std::string::npos || line.find("libopenblas") != std::string::npos)
      blas = line.substr(line.find('/'));
  }
  std::printf("BLAS loaded by LibTorch: %s\n", blas.empty() ? "(none mapped)" : blas.c_str());
  if (!blas.empty()) {
    EXPECT_NE(blas.find("openblas"), std::string::npos) << blas;
  }
}

TEST(DependenciesTest, ProtobufYamlXmlCairoSpdlog) {
  EXPECT_GE(GOOGLE_PROTOBUF_VERSION, 3000000);
  const YAML::Node node = YAML::Load("a: [1, 2]");
  EXPECT_EQ(node["a"][1].as<int>(), 2);
  pugi::xml_document doc;
  ASSERT_TRUE(doc.load_string("<r><x v='3'/></r>"));
  EXPECT_EQ(doc.child("r").child("x").attribute("v").as_int(), 3);
  cairo_surface_t* surface = cairo_image_surface_create(CAIRO_FORMAT_ARGB32, 8, 8);
  EXPECT_EQ(cairo_surface_status(surface), CAIRO_STATUS_SUCCESS);
  cairo_surface_destroy(surface);
  spdlog::set_level(spdlog::level::warn);
  EXPECT_EQ(spdlog::get_level(), spdlog::level::warn);
}

}  // namespace
