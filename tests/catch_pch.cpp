// Owns the precompiled Catch2 header that the test targets reuse (tests/CMakeLists.txt).
