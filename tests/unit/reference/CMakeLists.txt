# The independent CPU references of tests/support (lighting, ray casting, error metrics),
# checked by hand.
halfway_add_gtest(reference_lighting_test
    SOURCES
        default_scene_test.cpp
        degenerate_test.cpp
        lights_test.cpp
        normals_test.cpp
        raycast_test.cpp
    LIBS halfway_test_support)
