add_executable(fb-bench fb_bench.cpp)
target_link_libraries(fb-bench PRIVATE fb_blackboard CLI11::CLI11)
add_dependencies(fb-bench fbd)
# Keeps the benchmark building and running; its figures are never a pass condition.
add_test(NAME bench_quick COMMAND fb-bench --quick)
set_tests_properties(bench_quick PROPERTIES TIMEOUT 300 LABELS bench)
