// The README and docs/: the API example is the file that is built and run here, word for word;
// the README is the short one and every link in it and in docs/ leads to a file.
#include "fb_test_util.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

using namespace fbtest;

static std::string slurp(const std::string &p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

TEST(Readme, ApiExampleIsQuotedVerbatimAndRuns) {
  std::string readme = slurp(std::string(FB_SOURCE_DIR) + "/docs/blackboard.md");
  std::string example =
      slurp(std::string(FB_SOURCE_DIR) + "/shm_blackboard/examples/hello_blackboard.cpp");
  ASSERT_FALSE(example.empty());
  EXPECT_NE(readme.find(example), std::string::npos)
      << "docs/blackboard.md must quote shm_blackboard/examples/hello_blackboard.cpp verbatim";
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  auto r = run_capture({bin("fb-hello"), fbd.name()});
  EXPECT_EQ(r.rc, 0) << r.err;
  const std::string &out = r.out;
  EXPECT_NE(out.find("Head/pan = 0.40 (seq 1)"), std::string::npos) << out;
}

TEST(Readme, ApiExampleWithoutFbdSaysSoInOneLine) {
  auto r = run_capture({bin("fb-hello"), unique_name("nobody")});
  EXPECT_EQ(r.rc, 4) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_EQ(r.err.rfind("fb-hello: ", 0), 0u) << r.err;
}

// The component example is the SDK template's component (built against an install by
// Sdk.TemplateBuildsAgainstTheInstallAndRuns), quoted whole.
TEST(Readme, ComponentExampleIsTheTemplatesComponentVerbatim) {
  std::string readme = slurp(std::string(FB_SOURCE_DIR) + "/docs/components.md");
  std::string counter =
      slurp(std::string(FB_SOURCE_DIR) + "/examples/component_template/counter.cpp");
  ASSERT_FALSE(counter.empty());
  EXPECT_NE(readme.find(counter), std::string::npos)
      << "docs/components.md must quote examples/component_template/counter.cpp verbatim";
}

TEST(Readme, DemoProgramRunsAgainstALiveFbd) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  pid_t pid = spawn({bin("fb-bbdemo"), fbd.name(), "1.5"});
  EXPECT_EQ(exit_code(wait_exit(pid)), 0);
  auto bb = fbd.attach();
  auto x = bb.get("BallPerception/x");
  ASSERT_TRUE(x.ok());
  EXPECT_GE(x->seq, 5u) << "BallPerception wrote at 10 Hz";
  EXPECT_TRUE(bb.get("HeadYaw/velocity").ok()) << "Head reacted to the link";
}

// [daily-use] 10: a newcomer's README (at most 250 lines), the rest in docs/ and bench/README.md,
// and no link among them that leads nowhere.
TEST(Readme, IsShortAndEveryLinkLeadsToAFile) {
  namespace fs = std::filesystem;
  const fs::path root(FB_SOURCE_DIR);
  std::string readme = slurp((root / "README.md").string());
  EXPECT_LE(std::count(readme.begin(), readme.end(), '\n'), 250);
  std::vector<fs::path> pages{root / "README.md", root / "bench" / "README.md"};
  for (auto &e : fs::directory_iterator(root / "docs"))
    pages.push_back(e.path());
  const std::regex link(R"(\]\(([^)#:]+)(#[^)]*)?\))");
  int checked = 0;
  for (auto &page : pages) {
    std::string text = slurp(page.string());
    for (std::sregex_iterator m(text.begin(), text.end(), link), end; m != end; ++m, ++checked)
      EXPECT_TRUE(fs::exists(page.parent_path() / (*m)[1].str()))
          << page.filename() << " links to " << (*m)[1] << ", which is not there";
  }
  EXPECT_GT(checked, 15) << "the README's own links alone are more";
}
