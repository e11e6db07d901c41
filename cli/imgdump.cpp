// fb-imgdump: writes an image blob of the blackboard as PNG (fbctl get NAME --out FILE runs it).
//   fb-imgdump [-b NAME] VARIABLE FILE        exit 0 ok, 1 not an image / cannot write, 2 no such
//                                             variable or no value, 4 no blackboard
#include <cstdio>
#include <cstring>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "fb/blackboard.hpp"
#include "fb/nao/frame.hpp"

using namespace fb;

static int fail(int rc, const std::string &m) {
  std::fprintf(stderr, "fbctl: %s\n", m.c_str());
  return rc;
}

int main(int argc, char **argv) {
  std::string bbn = Blackboard::default_name();
  int a = 1;
  if (argc > 2 && std::string(argv[1]) == "-b") {
    bbn = argv[2];
    a = 3;
  }
  if (argc - a != 2)
    return fail(1, "usage: fb-imgdump [-b NAME] VARIABLE FILE");
  std::string name = argv[a], file = argv[a + 1];
  auto b = Blackboard::attach(bbn, "fb-imgdump");
  if (!b)
    return fail(4, b.message());
  auto h = b->find(name);
  if (!h)
    return fail(2, h.message());
  auto v = b->view(*h);
  if (!v)
    return fail(v.code() == Errc::type_mismatch ? 1 : 2, v.message());
  const BlobHeader &bh = v->header();
  if (bh.format == PixelFormat::none)
    return fail(1, "blob '" + name + "' has no image header (pixel format none): cannot write PNG");
  if (auto st = validate_image(bh, v->data().size()); !st)
    return fail(1, "blob '" + name + "': " + st.message());
  cv::Mat scratch;
  const cv::Mat bgr = nao::to_bgr(bh, v->data().data(), scratch);
  try {
    if (!cv::imwrite(file, bgr))
      return fail(1, "cannot write '" + file + "'");
  } catch (const cv::Exception &e) {
    return fail(1, "cannot write '" + file + "': " + e.what());
  }
  return 0;
}
