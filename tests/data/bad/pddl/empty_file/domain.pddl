; Defect: this domain file holds nothing but comments.

;; (define (domain mini-kitchen) ...)
   
