//! vtkxml
