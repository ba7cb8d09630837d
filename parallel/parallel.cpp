// Placeholder translation unit; the parallel module grows here.
namespace rve::parallel {}
