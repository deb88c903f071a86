find_package(GTest REQUIRED)
include(GoogleTest)

add_library(afterglow_test_helpers STATIC render_helpers.cpp)
target_link_libraries(afterglow_test_helpers PUBLIC afterglow_engine GTest::gtest GTest::gtest_main)

function(afterglow_test name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE afterglow_test_helpers)
  target_compile_definitions(${name} PRIVATE
    AFTERGLOW_BIN="$<TARGET_FILE:afterglow>"
    AFTERGLOW_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endfunction()

afterglow_test(test_render_analytic)
afterglow_test(test_accumulate)
afterglow_test(test_stability)
afterglow_test(test_specialisation)
afterglow_test(test_light_sampling)
# The same analytic renders again under the validation layer with
# synchronization validation: any message fails the test.
gtest_discover_tests(test_render_analytic TEST_PREFIX "validation." DISCOVERY_TIMEOUT 60
  PROPERTIES TIMEOUT 300 ENVIRONMENT "AFTERGLOW_TEST_VALIDATION=1")
afterglow_test(test_bvh)
# The BVH layout (its buffers' addresses, the block that gives them) under the validation layer.
# Synchronization validation does not follow accesses through device addresses.
gtest_discover_tests(test_bvh TEST_PREFIX "validation." TEST_FILTER "Bvh.BothLayouts*:Bvh.CoverSceneRenders" DISCOVERY_TIMEOUT 60
  PROPERTIES TIMEOUT 300 ENVIRONMENT "AFTERGLOW_TEST_VALIDATION=1")
afterglow_test(test_denoise)
# The denoise stage's barriers and buffers under synchronization validation (its
# buffers are read through their addresses, which the layer does not follow).
gtest_discover_tests(test_denoise TEST_PREFIX "validation." DISCOVERY_TIMEOUT 60
  PROPERTIES TIMEOUT 300 ENVIRONMENT "AFTERGLOW_TEST_VALIDATION=1")
afterglow_test(test_trace_fraction)
# The geometry pass, the untraced pixels' reads of their neighbours and the denoise stage after them, under
# synchronization validation.
gtest_discover_tests(test_trace_fraction TEST_PREFIX "validation." TEST_FILTER "TraceFraction.Every*:TraceFraction.Lost*:TraceFraction.Untraced*"
  DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 ENVIRONMENT "AFTERGLOW_TEST_VALIDATION=1")
afterglow_test(test_mesh)
# The triangles' buffers, BVH and mesh lights under the validation layer.
gtest_discover_tests(test_mesh TEST_PREFIX "validation." TEST_FILTER "Mesh.Orbit*:Mesh.MeshLight*" DISCOVERY_TIMEOUT 60
  PROPERTIES TIMEOUT 300 ENVIRONMENT "AFTERGLOW_TEST_VALIDATION=1")
afterglow_test(test_scene_loader)
afterglow_test(test_mesh_file)  # OBJ and glTF meshes (tinyobjloader, tinygltf; gltfpack and the bunny when installed)
afterglow_test(test_cli)
afterglow_test(test_failures)
afterglow_test(test_camera)
afterglow_test(test_chain_reprojection)
# The chain's images, the short history and their barriers under synchronization validation.
gtest_discover_tests(test_chain_reprojection TEST_PREFIX "validation." DISCOVERY_TIMEOUT 60
  PROPERTIES TIMEOUT 300 ENVIRONMENT "AFTERGLOW_TEST_VALIDATION=1")

# The viewer needs a window build and an X server: Xvfb via xvfb-run.
find_program(XVFB_RUN xvfb-run)
if(AFTERGLOW_WITH_WINDOW AND XVFB_RUN)
  afterglow_test(test_view)
endif()

# The report in --quick mode, checked for real properties of its output, every answer's value
# recomputed from its CSV; and the committed report (docs/results.md), checked the same way.
find_package(Python3 COMPONENTS Interpreter REQUIRED)
add_test(NAME report.quick
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/tests/check_report.py run $<TARGET_FILE:afterglow>
          ${CMAKE_BINARY_DIR}/report-quick)
set_tests_properties(report.quick PROPERTIES TIMEOUT 600)
add_test(NAME report.committed
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/tests/check_report.py check ${CMAKE_SOURCE_DIR}/docs/results
          ${CMAKE_SOURCE_DIR}/docs/results.md)

# Every ablation of tools/bench/ablate.py still applies to the shaders and compiles (a stale one
# would measure nothing).
add_test(NAME tools.ablations
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/tools/bench/ablate.py --exe $<TARGET_FILE:afterglow>
          --build-only ${CMAKE_BINARY_DIR}/ablations --ablation all)

# The GPU bundle from an empty folder, with the bundle's libraries alone, on this machine's driver.
# A release build's: a sanitizer build carries its runtimes and is about ten times larger.
if(NOT AFTERGLOW_SANITIZE)
  add_test(NAME gpu.bundle COMMAND ${CMAKE_SOURCE_DIR}/tests/check_bundle.sh ${CMAKE_BINARY_DIR})
  set_tests_properties(gpu.bundle PROPERTIES TIMEOUT 300)
endif()

# The peer renderer (Mitsuba 3) converges to our images; skipped without Mitsuba.
add_test(NAME peer.mitsuba
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/tests/check_peer.py $<TARGET_FILE:afterglow>)
set_tests_properties(peer.mitsuba PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77)

# The scheduler's side on a real single-node Slurm cluster on localhost, started and stopped by the
# script (tools/farm, docs/farm.md); skipped without Slurm and munge (tools/install-deps.sh --with-farm).
add_test(NAME farm.slurm
  COMMAND ${CMAKE_SOURCE_DIR}/tests/farm/run_farm_test.sh $<TARGET_FILE:afterglow>)
set_tests_properties(farm.slurm PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77 LABELS farm)

# Long runs (tools/bench/soak.py, docs/reliability.md): not in the default suite; `ctest --preset soak`.
add_test(NAME soak.render COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/tools/bench/soak.py render $<TARGET_FILE:afterglow>)
set_tests_properties(soak.render PROPERTIES TIMEOUT 1800 LABELS soak)
if(AFTERGLOW_WITH_WINDOW AND XVFB_RUN)
  add_test(NAME soak.view COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/tools/bench/soak.py view $<TARGET_FILE:afterglow>)
  set_tests_properties(soak.view PROPERTIES TIMEOUT 1800 LABELS soak)
endif()
