# Pixels unchanged (issue 16): the corpus, the gallery, the tutorial, the accuracy suite's hard
# cases and S1-S4 rendered by `halfway render` decode to exactly the pixels 89b3fb5 rendered
# (baseline_89b3fb5.json here, its exceptions with their reasons); a mismatch leaves this
# build's render in pixel_identity_diff/ of this build folder.
add_test(NAME pixel_identity
         COMMAND ${HALFWAY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_pixel_identity.py
                 $<TARGET_FILE:halfway> $<TARGET_FILE:bench_load>
                 ${CMAKE_CURRENT_BINARY_DIR}/pixel_identity_diff)
set_tests_properties(pixel_identity PROPERTIES LABELS ${halfway_test_tier} TIMEOUT 120)
