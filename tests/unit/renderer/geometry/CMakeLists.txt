halfway_add_gtest(geometry_test
    SOURCES
        auto_tessellation_test.cpp
        camera_matrices_test.cpp
        mesh_builder_test.cpp
        newell_test.cpp
        normal_matrix_test.cpp
        primitives_test.cpp
        teapot_test.cpp
        triangulate_test.cpp
    LIBS halfway::renderer)
