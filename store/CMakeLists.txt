# The study store (docs/storage.md): the StudyStore interface, its SQLite and PostgreSQL backends
# and their migrations, and what stores share (pg_conn: libpq connections and versioned
# migrations; store_url: where a store lives). The server (its studies, and the run log through
# pg_conn) and the CLI (the studies it spreads over servers) both link it; it has no network code
# but libpq's.
# PostgreSQL (store/pg_conn.h): Debian's libpq-dev.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBPQ REQUIRED IMPORTED_TARGET libpq)
add_library(wxroute_store STATIC study_store.cc study_store_pg.cc pg_conn.cc store_url.cc)
target_include_directories(wxroute_store PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(wxroute_store PUBLIC wxroute::core PkgConfig::LIBPQ
                                     PRIVATE SQLite::SQLite3 spdlog::spdlog)
